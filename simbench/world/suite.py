"""Suite files: TOML descriptions of a benchmark's world, tracks and protocol.

A suite fixes everything about the world except the detector: the table, workspace and bin,
the camera, the depth-noise parameters, the episode protocol, and per track the object
counts, families and material mix. Parsing is strict: an unknown key or a wrong type is a
:class:`SuiteError` with a one-line message naming the key, so a typo never silently falls
back to a default.

Seeding (docs/evaluation.md): a scene's object set is a function of (suite, track, scene index); a
trial's layout and noise are a function of (suite, track, scene, trial, seed). Both derive
from :func:`stable_seed`, which hashes strings with CRC32 (Python's ``hash`` is salted).
"""

from __future__ import annotations

import dataclasses
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simbench.api.materials import MATERIAL_KINDS
from simbench.resources import package_path

SUITES_DIR = package_path("scenes")


class SuiteError(ValueError):
    """A suite file that cannot be used; the message is one line naming the problem."""


def stable_seed(*parts: object) -> np.random.SeedSequence:
    """A SeedSequence from a tuple of strings/ints, identical across processes and runs."""
    words = [zlib.crc32(str(p).encode()) for p in parts]
    return np.random.SeedSequence(words)


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    """Instantiate a dataclass from a dict, rejecting unknown keys and checking types."""
    if not isinstance(data, dict):
        raise SuiteError(f"{where}: expected a table, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise SuiteError(f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(fields)}")
    defaults = cls()  # every table dataclass has defaults; their types drive the checks
    kwargs = {}
    for name, value in data.items():
        default = getattr(defaults, name)
        if isinstance(default, bool) and not isinstance(value, bool):
            raise SuiteError(f"{where}.{name}: expected true/false, got {value!r}")
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise SuiteError(f"{where}.{name}: expected a number, got {value!r}")
            value = type(default)(value) if isinstance(default, float) else value
        if isinstance(default, tuple):
            if not isinstance(value, list) or len(value) != len(default):
                raise SuiteError(f"{where}.{name}: expected a list of {len(default)} numbers, got {value!r}")
            value = tuple(float(v) for v in value)
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise SuiteError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class TableConfig:
    """The table top is the plane z = 0 of the world (the Panda base stands on it)."""

    size: tuple[float, float] = (1.2, 1.4)  # x, y extent in metres
    center: tuple[float, float] = (0.35, 0.0)
    thickness: float = 0.04
    legs_height: float = 0.72  # table top above the floor (a standard lab table)


@dataclass(frozen=True)
class WorkspaceConfig:
    """Axis-aligned region of the table where objects are dropped and must rest."""

    center: tuple[float, float] = (0.5, 0.0)
    size: tuple[float, float] = (0.30, 0.30)
    drop_height: float = 0.04  # highest release gap above the pile under the drop point (m)
    settle_time: float = 2.0  # simulated seconds allowed for a layout to come to rest
    rest_speed: float = 0.01  # m/s: an object is at rest below this speed
    max_redrops: int = 4
    upright_fraction: float = 0.6  # drops released standing (random yaw); the rest in any orientation

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points (…,2) lie inside the workspace shrunk by ``margin``."""
        c, h = np.asarray(self.center), np.asarray(self.size) / 2 - margin
        return np.all(np.abs(np.asarray(xy)[..., :2] - c) <= h, axis=-1)


@dataclass(frozen=True)
class BinConfig:
    """Open container beside the workspace where picked objects are placed."""

    center: tuple[float, float] = (0.40, 0.42)
    inner_size: tuple[float, float] = (0.26, 0.22)
    wall_height: float = 0.10
    wall_thickness: float = 0.01


@dataclass(frozen=True)
class CameraConfig:
    width: int = 640
    height: int = 480


@dataclass(frozen=True)
class ProtocolConfig:
    """Episode protocol (docs/evaluation.md); defaults are GA-Grasp Appendix A.4's."""

    max_attempts_factor: float = 2.0  # max attempts = factor × objects
    consecutive_failures: int = 0  # 0 = no limit; the VGN preset uses 2
    lift_height: float = 0.20  # metres above the grasp before the return move
    pregrasp_distance: float = 0.10  # metres back along the approach axis


@dataclass(frozen=True)
class TrackConfig:
    """One track: which objects a scene holds."""

    name: str = ""
    objects: tuple[int, ...] = ()  # object count of each listed scene
    extra_objects: tuple[int, int] = (6, 8)  # count range for scenes past the listed ones
    materials: dict[str, float] = field(default_factory=dict)  # kind -> probability
    families: tuple[str, ...] = ()  # empty = all families
    mesh_folder: str = ""  # optional folder of user OBJ/STL meshes to draw from

    def n_objects(self, scene: int, rng: np.random.Generator) -> int:
        """Object count of a scene (1-based index)."""
        if 1 <= scene <= len(self.objects):
            return self.objects[scene - 1]
        lo, hi = self.extra_objects
        return int(rng.integers(lo, hi + 1))


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    table: TableConfig
    workspace: WorkspaceConfig
    bin: BinConfig
    camera: CameraConfig
    protocol: ProtocolConfig
    noise: dict[str, dict[str, Any]]  # model name -> parameters (validated by sensing)
    tracks: dict[str, TrackConfig]
    source: str = ""  # path the suite was loaded from

    def track(self, name: str) -> TrackConfig:
        if name not in self.tracks:
            raise SuiteError(f"suite {self.name!r} has no track {name!r}; tracks: {', '.join(self.tracks)}")
        return self.tracks[name]

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, for manifests and configuration hashes."""
        return dataclasses.asdict(self)


def _track(name: str, data: dict[str, Any]) -> TrackConfig:
    where = f"tracks.{name}"
    if not isinstance(data, dict):
        raise SuiteError(f"{where}: expected a table")
    data = dict(data)
    known = {f.name for f in dataclasses.fields(TrackConfig)} - {"name"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise SuiteError(f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    objects = data.get("objects", [])
    if not isinstance(objects, list) or not all(isinstance(n, int) and n > 0 for n in objects):
        raise SuiteError(f"{where}.objects: expected a list of positive integers, got {objects!r}")
    extra = data.get("extra_objects", [6, 8])
    if (not isinstance(extra, list) or len(extra) != 2 or not all(isinstance(n, int) for n in extra)
            or not 0 < extra[0] <= extra[1]):
        raise SuiteError(f"{where}.extra_objects: expected [min, max] positive integers, got {extra!r}")
    materials = data.get("materials", {"general": 1.0})
    if not isinstance(materials, dict) or not materials:
        raise SuiteError(f"{where}.materials: expected a table of kind = probability")
    for kind, p in materials.items():
        if kind not in MATERIAL_KINDS:
            raise SuiteError(f"{where}.materials: unknown material {kind!r}; known: {', '.join(MATERIAL_KINDS)}")
        if not isinstance(p, (int, float)) or p < 0:
            raise SuiteError(f"{where}.materials.{kind}: expected a non-negative number, got {p!r}")
    if sum(materials.values()) <= 0:
        raise SuiteError(f"{where}.materials: probabilities sum to zero")
    families = data.get("families", [])
    if not isinstance(families, list) or not all(isinstance(f, str) for f in families):
        raise SuiteError(f"{where}.families: expected a list of family names")
    mesh_folder = data.get("mesh_folder", "")
    if not isinstance(mesh_folder, str):
        raise SuiteError(f"{where}.mesh_folder: expected a path string")
    return TrackConfig(
        name=name, objects=tuple(objects), extra_objects=(extra[0], extra[1]),
        materials={k: float(v) for k, v in materials.items()}, families=tuple(families),
        mesh_folder=mesh_folder,
    )


def load_suite(name_or_path: str | Path) -> Suite:
    """Load a suite by name (``table4`` -> ``simbench/scenes/table4.toml``) or by path."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        path = SUITES_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in SUITES_DIR.glob("*.toml")))
        raise SuiteError(f"suite {str(name_or_path)!r} not found (built-in suites: {known})")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SuiteError(f"{path}: malformed TOML: {exc}") from None
    return parse_suite(data, source=str(path))


def parse_suite(data: dict[str, Any], source: str = "") -> Suite:
    data = dict(data)
    known = {"suite", "table", "workspace", "bin", "camera", "protocol", "noise", "tracks"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise SuiteError(f"unknown top-level table(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    head = data.get("suite", {})
    if not isinstance(head, dict) or not isinstance(head.get("name", None), str):
        raise SuiteError("[suite] must give a name")
    tracks_data = data.get("tracks", {})
    if not isinstance(tracks_data, dict) or not tracks_data:
        raise SuiteError("[tracks] must define at least one track")
    noise = data.get("noise", {})
    if not isinstance(noise, dict):
        raise SuiteError("[noise] must be a table of model tables")
    from simbench.sensing.depth_noise import DepthNoiseConfig

    try:
        DepthNoiseConfig.from_dict(noise)
    except (TypeError, ValueError) as exc:
        raise SuiteError(f"noise: {exc}") from None
    camera = _build(CameraConfig, data.get("camera", {}), "camera")
    if camera.width < 16 or camera.height < 16:
        raise SuiteError(f"camera: resolution {camera.width}x{camera.height} is too small")
    return Suite(
        name=head["name"],
        description=str(head.get("description", "")),
        table=_build(TableConfig, data.get("table", {}), "table"),
        workspace=_build(WorkspaceConfig, data.get("workspace", {}), "workspace"),
        bin=_build(BinConfig, data.get("bin", {}), "bin"),
        camera=camera,
        protocol=_build(ProtocolConfig, data.get("protocol", {}), "protocol"),
        noise=noise,
        tracks={name: _track(name, t) for name, t in tracks_data.items()},
        source=source,
    )
