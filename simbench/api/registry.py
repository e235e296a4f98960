"""Detector registry: built-ins, installed plugins, and ``module:Class`` specs.

``get_detector(spec, **kwargs)`` resolves ``spec`` in this order:

1. a built-in name registered with ``@register(name)`` (the modules of :data:`BUILTINS` are
   imported lazily on first lookup);
2. an entry point named ``spec`` in the group ``simbench.detectors``, e.g. in a plugin's
   ``pyproject.toml``: ``[project.entry-points."simbench.detectors"] mine = "pkg.mod:MyDet"``;
3. ``"package.module:ClassName"``: import the module, take the attribute;
4. ``exec:CMD ARGS`` or ``remote:ADDR``: a detector in another process, spoken to over the
   detector protocol (:mod:`simbench.protocol.remote`, docs/protocol.md).

Options may ride in the spec as ``NAME[key=value;key=value]`` (e.g.
``ga_grasp[weights=runs/x/model.pt]``), so one string names a configured detector everywhere
(the CLI, the run manifest, spawned workers). Values are Python literals when they parse as
one (``2``, ``0.5``, ``True``), else strings; explicit ``**kwargs`` win over spec options.

A class with a ``Config`` dataclass (every built-in) is called with that config filled from
the options (:func:`simbench.api.config.build_config`: unknown keys and ill-typed values are
a :class:`~simbench.api.config.DetectorConfigError`); any other class or factory is called
with the options as ``**kwargs``. The result must satisfy
:class:`~simbench.api.detector.DetectorLike`. Unknown specs raise
:class:`UnknownDetectorError` naming the known detectors.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any, TypeVar

from simbench.api.config import build_config
from simbench.api.detector import DetectorLike

__all__ = [
    "BUILTINS",
    "ENTRY_POINT_GROUP",
    "Builtin",
    "UnknownDetectorError",
    "register",
    "builtin_summaries",
    "detector_factory",
    "get_detector",
    "list_detectors",
    "list_plugins",
    "parse_spec",
    "split_specs",
    "trainable",
]

ENTRY_POINT_GROUP = "simbench.detectors"


@dataclass(frozen=True)
class Builtin:
    """Where a built-in detector lives: the module that registers it, the module whose
    ``add_train_command(tsub, name)`` adds ``simbench train NAME`` ("" for no training), and
    its one-line summary (the class docstring's first line; listed without importing it)."""

    module: str
    train: str = ""
    summary: str = ""


BUILTINS: dict[str, Builtin] = {
    "oracle": Builtin("simbench.detectors.oracle.detector",
                         summary="Privileged oracle: analytic antipodal grasps on the true meshes, collision-checked."),
    "antipodal": Builtin("simbench.detectors.antipodal",
                         summary="Classical antipodal sampling on the depth cloud (GPD / Dex-Net style, no learning)."),
    "ga_grasp": Builtin("simbench.detectors.ga_grasp.detector", "simbench.detectors.ga_grasp.cli",
                         summary="GA-Grasp: RGB + depth + normal sparse U-Net, trained on simbench data."),
    "ggcnn": Builtin("simbench.detectors.planar.ggcnn", "simbench.detectors.planar.cli",
                         summary="GG-CNN: depth → Q/angle/width maps → top-down grasps (trained weights)."),
    "grconvnet": Builtin("simbench.detectors.planar.grconvnet", "simbench.detectors.planar.cli",
                         summary="GR-ConvNet: RGB-D → Q/angle/width maps → top-down grasps (trained weights)."),
    "locnet": Builtin("simbench.detectors.locnet.detector", "simbench.detectors.locnet.cli",
                         summary="LocNet + ViewAngleNet: location heatmap, view-angle classes, feasible grasp search."),
    "hudr": Builtin("simbench.detectors.hudr.detector",
                         summary="Yin et al.'s HUDR pipeline with a classical segmenter (no learning, no weights)."),
    "monodepth": Builtin("simbench.detectors.monodepth.detector", "simbench.detectors.monodepth.cli",
                         summary="RGB only: learned monocular depth (Tan et al.'s premise) -> antipodal grasps."),
}
_BUILTIN_MODULES = [b.module for b in BUILTINS.values()]
REMOTE_PREFIXES = ("exec:", "remote:")  # a detector in another process (docs/protocol.md)

_REGISTRY: dict[str, Callable[..., Any]] = {}
_builtins_loaded = False

T = TypeVar("T")


class UnknownDetectorError(ValueError):
    """No built-in, plugin or importable ``module:Class`` matches the spec."""


def register(name: str) -> Callable[[T], T]:
    """Class decorator registering a built-in detector under ``name``.

    Sets ``cls.name = name`` when the class has no name of its own. Registering a different
    object under a taken name is an error; re-registering the same one is a no-op.
    """

    def deco(cls: T) -> T:
        prev = _REGISTRY.get(name)
        if prev is not None and prev is not cls and _qualname(prev) != _qualname(cls):
            raise ValueError(f"detector name {name!r} already registered by {_qualname(prev)}")
        if not getattr(cls, "name", ""):
            cls.name = name  # type: ignore[attr-defined]
        _REGISTRY[name] = cls  # type: ignore[assignment]
        return cls

    return deco


def _qualname(obj: Any) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


def _import_optional(module: str) -> bool:
    """Import ``module``; False if that exact module does not exist (other errors propagate)."""
    try:
        importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            raise
        return False
    return True


def _load_builtins() -> None:
    global _builtins_loaded
    if not _builtins_loaded:
        for module in _BUILTIN_MODULES:
            _import_optional(module)
        _builtins_loaded = True


def _plugins() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def _known_names() -> list[str]:
    _load_builtins()
    return sorted(set(_REGISTRY) | set(_plugins()))


def _unknown(spec: str, why: str = "") -> UnknownDetectorError:
    known = ", ".join(_known_names()) or "none"
    reason = f" ({why})" if why else ""
    return UnknownDetectorError(
        f"unknown detector {spec!r}{reason}; known: {known}; or give 'package.module:Class'")


def _add_cwd_to_path() -> None:
    """Let ``my_detector:Class`` find ``./my_detector.py``, as ``python -m`` would.

    The ``simbench`` console script's ``sys.path[0]`` is its own bin folder, not the
    working directory. Spawned workers inherit the parent's ``sys.path``.
    """
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)


def _resolve(spec: str) -> Callable[..., Any]:
    _load_builtins()
    if spec in _REGISTRY:
        return _REGISTRY[spec]
    plugin = _plugins().get(spec)
    if plugin is not None:
        return plugin.load()  # type: ignore[no-any-return]
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise _unknown(spec)
    _add_cwd_to_path()
    if not _import_optional(module):
        raise _unknown(spec, f"no module {module!r}")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise _unknown(spec, f"module {module!r} has no {attr!r}")
        obj = getattr(obj, part)
    return obj  # type: ignore[no-any-return]


def parse_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """Split ``NAME[key=value;...]`` into ``NAME`` and its options (module docstring)."""
    spec = spec.strip()
    if not spec.endswith("]") or "[" not in spec:
        return spec, {}
    base, _, body = spec[:-1].partition("[")
    options: dict[str, Any] = {}
    for item in filter(None, (x.strip() for x in body.split(";"))):
        key, eq, text = item.partition("=")
        if not eq or not all(part.isidentifier() for part in key.strip().split(".")):
            raise UnknownDetectorError(f"bad detector option {item!r} in {spec!r}: expected key=value")
        try:
            value: Any = ast.literal_eval(text.strip())
        except (ValueError, SyntaxError):
            value = text.strip()
        options[key.strip()] = value
    return base.strip(), options


def split_specs(text: str) -> list[str]:
    """Split a comma-separated list of specs, ignoring commas inside ``[...]`` options."""
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    out.append(cur)
    return [s.strip() for s in out if s.strip()]


def builtin_summaries() -> list[tuple[str, str]]:
    """``(name, summary)`` of every built-in, sorted by name, importing none of them."""
    return sorted((name, b.summary) for name, b in BUILTINS.items())


def trainable() -> list[tuple[str, str]]:
    """``(name, train module)`` of every built-in with a ``simbench train`` command."""
    return [(name, b.train) for name, b in BUILTINS.items() if b.train]


def detector_factory(spec: str) -> Callable[..., Any]:
    """The class or factory ``spec`` names (options ignored), without building a detector."""
    return _resolve(parse_spec(spec)[0])


def get_detector(spec: str, **kwargs: Any) -> DetectorLike:
    """Instantiate the detector ``spec`` (built-in name, plugin name, or ``module:Class``,
    optionally with ``[key=value;...]`` options)."""
    if spec.startswith(REMOTE_PREFIXES):  # another process: simbench.protocol.remote
        remote = importlib.import_module("simbench.protocol.remote")
        return remote.RemoteDetector(spec, **kwargs)  # type: ignore[no-any-return]
    spec, options = parse_spec(spec)
    kwargs = {**options, **kwargs}
    factory = _resolve(spec)
    if not callable(factory):
        raise TypeError(f"detector {spec!r} resolved to non-callable {factory!r}")
    config_cls = getattr(factory, "Config", None)
    if isinstance(factory, type) and dataclasses.is_dataclass(config_cls):
        det = factory(build_config(config_cls, kwargs, spec))  # type: ignore[arg-type]
    else:
        det = factory(**kwargs)
    missing = [a for a in ("name", "needs_privileged", "detect", "reset") if not hasattr(det, a)]
    if missing or not callable(det.detect):
        raise TypeError(
            f"detector {spec!r} ({_qualname(type(det))}) lacks {', '.join(missing) or 'detect()'}; "
            "subclass simbench.detectors.Detector")
    return det  # type: ignore[no-any-return]


def _first_doc_line(obj: Any) -> str:
    doc = getattr(obj, "__doc__", None) or ""
    for line in doc.strip().splitlines():
        if line.strip():
            return line.strip()
    return ""


def list_detectors() -> list[tuple[str, str]]:
    """``(name, one-line description)`` for built-ins then plugins, each sorted by name.

    The description is the first docstring line; a plugin that fails to load is listed with
    the error instead.
    """
    _load_builtins()
    rows = [(n, _first_doc_line(_REGISTRY[n])) for n in sorted(_REGISTRY)]
    return rows + [row for row in list_plugins() if row[0] not in _REGISTRY]


def list_plugins() -> list[tuple[str, str]]:
    """``(name, one-line description)`` of the installed entry-point plug-ins, sorted; one that
    fails to load is listed with the error instead."""
    rows = []
    for name, ep in sorted(_plugins().items()):
        try:
            rows.append((name, _first_doc_line(ep.load())))
        except Exception as exc:  # noqa: BLE001 - listing must not die on one bad plugin
            rows.append((name, f"(plugin {ep.value} failed to load: {type(exc).__name__}: {exc})"))
    return rows
