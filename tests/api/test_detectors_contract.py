"""Observation / Privileged checks, the Detector base class and the registry's resolution."""

from __future__ import annotations

import sys
import types
from importlib.metadata import EntryPoint

import numpy as np
import pytest

from simbench.api import (
    Detector,
    DetectorLike,
    Observation,
    Privileged,
    UnknownDetectorError,
    get_detector,
    list_detectors,
    register,
    registry,
)
from simbench.api.grasps import GraspSet

H, W = 4, 6


def make_obs(**overrides) -> Observation:
    kw = dict(rgb=np.zeros((H, W, 3), np.uint8), depth=np.ones((H, W), np.float32),
              K=np.array([[5.0, 0, 3], [0, 5, 2], [0, 0, 1]]), world_T_cam=np.eye(4))
    kw.update(overrides)
    return Observation(**kw)


class Constant(Detector):
    """Always proposes one top-down grasp at the image centre.

    Second line is not part of the description.
    """

    def __init__(self, score: float = 1.0) -> None:
        self.score = score
        self.seed: int | None = None

    def reset(self, seed: int) -> None:
        self.seed = seed

    def detect(self, obs: Observation) -> GraspSet:
        return GraspSet.from_components([self.score], [0.04], np.eye(3)[None], [[0, 0, 0.5]])


@pytest.fixture
def clean_registry(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", {})
    monkeypatch.setattr(registry, "_builtins_loaded", False)
    monkeypatch.setattr(registry, "_BUILTIN_MODULES", [])
    monkeypatch.setattr(registry, "entry_points", lambda group: [])
    return registry


def test_observation_checks_and_helpers() -> None:
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    obs = make_obs(world_T_cam=T)
    assert (obs.height, obs.width) == (H, W) and obs.privileged is None
    np.testing.assert_allclose(obs.cam_T_world @ T, np.eye(4))
    with pytest.raises(ValueError, match="depth must be"):
        make_obs(depth=np.ones((H, W), np.float64))
    with pytest.raises(ValueError, match="rgb must be"):
        make_obs(rgb=np.zeros((H, W), np.uint8))
    with pytest.raises(ValueError, match="K must be"):
        make_obs(K=np.eye(4))


def test_privileged_lengths_and_lookup() -> None:
    verts, faces = np.zeros((3, 3)), np.array([[0, 1, 2]])
    p = Privileged(clean_depth=np.ones((H, W), np.float32),
                   segmentation=np.full((H, W), -1, np.int32), object_ids=np.array([0, 3]),
                   object_names=("cup", "can"), object_poses=np.stack([np.eye(4)] * 2),
                   object_meshes=((verts, faces),) * 2, object_kinds=("transparent", "general"),
                   table_height=0.0)
    assert p.index_of(3) == 1
    with pytest.raises(KeyError):
        p.index_of(1)
    with pytest.raises(ValueError, match="object_names has 1"):
        Privileged(**{**p.__dict__, "object_names": ("cup",)})
    assert make_obs(privileged=p).privileged is p


def test_detector_base_contract() -> None:
    det = Constant()
    assert isinstance(det, DetectorLike) and det.needs_privileged is False
    det.reset(7)
    assert det.seed == 7
    assert len(det.detect(make_obs()).validate()) == 1
    with pytest.raises(TypeError):
        Detector()  # type: ignore[abstract]


def test_register_and_get_builtin(clean_registry) -> None:
    cls = register("constant")(Constant)
    assert cls is Constant and Constant.name == "constant"
    det = get_detector("constant", score=0.3)
    assert isinstance(det, Constant) and det.score == 0.3
    desc = "Always proposes one top-down grasp at the image centre."
    assert list_detectors() == [("constant", desc)]
    register("constant")(Constant)  # same class again: fine
    with pytest.raises(ValueError, match="already registered"):
        register("constant")(type("Other", (Constant,), {}))


def test_missing_builtin_modules_are_skipped(clean_registry, monkeypatch) -> None:
    monkeypatch.setattr(registry, "_BUILTIN_MODULES", ["simbench.detectors.not_written_yet"])
    assert list_detectors() == []


def test_builtin_with_broken_import_is_an_error(clean_registry, monkeypatch) -> None:
    monkeypatch.setattr(registry, "_BUILTIN_MODULES", ["simbench_fake_outer"])

    def fake_import(name):  # the module exists but one of its own imports is missing
        raise ModuleNotFoundError("No module named 'dependency'", name="dependency")

    monkeypatch.setattr(registry.importlib, "import_module", fake_import)
    with pytest.raises(ModuleNotFoundError, match="dependency"):
        list_detectors()


def test_entry_point_plugin(clean_registry, monkeypatch) -> None:
    mod = types.ModuleType("simbench_fake_plugin")
    mod.Plugin = Constant
    monkeypatch.setitem(sys.modules, "simbench_fake_plugin", mod)
    ep = EntryPoint(name="mine", value="simbench_fake_plugin:Plugin",
                    group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [ep] if group == ep.group else [])
    assert isinstance(get_detector("mine", score=0.5), Constant)
    assert [n for n, _ in list_detectors()] == ["mine"]


def test_module_class_spec(clean_registry) -> None:
    det = get_detector(f"{__name__}:Constant", score=0.2)
    assert isinstance(det, Constant) and det.score == 0.2


def test_unknown_detector_messages(clean_registry) -> None:
    register("constant")(Constant)
    for spec, why in [("nope", "unknown detector 'nope'"), ("no_such_module_xyz:Det", "no module"),
                      (f"{__name__}:Missing", "has no 'Missing'")]:
        with pytest.raises(UnknownDetectorError, match=why) as info:
            get_detector(spec)
        msg = str(info.value)
        assert isinstance(info.value, ValueError) and "\n" not in msg and "known: constant" in msg


def test_not_a_detector_is_rejected(clean_registry) -> None:
    register("thing")(type("Thing", (), {"__init__": lambda self: None}))
    with pytest.raises(TypeError, match="lacks"):
        get_detector("thing")


def test_real_registry_lists_without_error() -> None:
    for name, desc in list_detectors():  # built-ins written later, or none yet
        assert name and isinstance(desc, str)


def test_detector_spec_options() -> None:
    from simbench.api.registry import UnknownDetectorError, parse_spec, split_specs

    assert parse_spec("antipodal") == ("antipodal", {})
    assert parse_spec("ga_grasp[weights=runs/x/model.pt; per_seed=2; fast=True]") == (
        "ga_grasp", {"weights": "runs/x/model.pt", "per_seed": 2, "fast": True})
    assert split_specs("oracle,antipodal[n_seeds=50;mu=0.4],random") == [
        "oracle", "antipodal[n_seeds=50;mu=0.4]", "random"]
    det = get_detector("antipodal[n_seeds=50]")
    assert det.n_seeds == 50
    with pytest.raises(UnknownDetectorError, match="expected key=value"):
        parse_spec("antipodal[n_seeds]")
