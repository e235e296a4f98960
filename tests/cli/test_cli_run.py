"""End to end through the CLI: a short run writes the run directory and Table 4; bad detectors
are recorded, not fatal; user errors are one line with exit code 2."""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.detector import Detector
from simbench.api.grasps import GraspSet
from simbench.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TINY_SUITE = """
[suite]
name = "tiny"
[protocol]
max_attempts_factor = 1.0
[tracks.general]
objects = [2]
materials = { general = 1.0 }
"""


class GarbageDetector(Detector):
    """Returns NaN, then a wrong shape, then a non-orthonormal R, then raises."""

    name = "garbage"

    def __init__(self) -> None:
        self.calls = 0

    def detect(self, obs):
        self.calls += 1
        top_down = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)
        kind = self.calls % 4
        if kind == 1:
            return GraspSet.from_components(scores=[1.0], widths=[np.nan], R=top_down[None], t=[[0, 0, 0.4]])
        if kind == 2:
            return GraspSet.from_array(np.zeros((3, 12)))
        if kind == 3:
            return GraspSet.from_components(scores=[1.0], widths=[0.05], R=2 * top_down[None], t=[[0, 0, 0.4]])
        raise RuntimeError("boom")


@pytest.fixture()
def tiny_suite(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_SUITE)
    return path


def test_short_run_writes_run_directory_and_table4(tmp_path, tiny_suite, monkeypatch, capsys):
    # As in the README: run from the folder that holds my_detector.py.
    monkeypatch.chdir(EXAMPLES)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(EXAMPLES))])
    out = tmp_path / "run"
    rc = main(["run", "--detector", "my_detector:TopDownCentre", "--suite", str(tiny_suite),
               "--scenes", "1", "--trials", "1", "--out", str(out)])
    assert rc == 0
    for name in ("manifest.json", "attempts.parquet", "episodes.parquet", "report.md", "table4.csv", "table4.tex"):
        assert (out / name).is_file(), name
    printed = capsys.readouterr().out
    for column in ("Scene", "Objects", "Attempts", "Success Rate", "Completion Rate", "Total"):
        assert column in printed
    att = pd.read_parquet(out / "attempts.parquet")
    eps = pd.read_parquet(out / "episodes.parquet")
    for col in ("track", "scene", "trial", "attempt", "detector", "object", "outcome", "success", "score",
                "width", "detect_s", "exec_s"):
        assert col in att.columns
    assert len(eps) == 1 and eps.n_objects.iloc[0] == 2
    assert eps.attempts.iloc[0] == att.outcome.isin(["success", "missed", "slipped", "dropped", "unreachable",
                                                     "collision", "ik_failure", "detector_error"]).sum()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["detector"] == "my_detector:TopDownCentre" and manifest["suite"]["name"] == "tiny"
    csv = (out / "table4.csv").read_text()
    assert "Total" in csv


def test_garbage_detector_gives_detector_errors_and_the_run_completes(tmp_path, tiny_suite, monkeypatch):
    monkeypatch.setitem(sys.modules, "garbage_mod", sys.modules[__name__])
    out = tmp_path / "run"
    rc = main(["run", "--detector", f"{__name__}:GarbageDetector", "--suite", str(tiny_suite),
               "--scenes", "1", "--trials", "1", "--out", str(out)])
    assert rc == 0
    att = pd.read_parquet(out / "attempts.parquet")
    assert (att.outcome == "detector_error").all() and len(att) == 2  # max_attempts = 1.0 x 2 objects
    eps = pd.read_parquet(out / "episodes.parquet")
    assert eps.end_reason.iloc[0] == "max_attempts" and not eps.cleared.iloc[0]


@pytest.mark.parametrize("argv, message", [
    (["run", "--detector", "no_such_detector", "--scenes", "1"], "unknown detector"),
    (["run", "--detector", "oracle", "--scenes", "-1"], None),
    (["run", "--detector", "oracle", "--track", "nope"], "no track"),
])
def test_user_errors_exit_2_without_writing(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) if message is None else _no_raise():
        rc = main(argv)
        assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") <= 2 and "error" in err
    if message:
        assert message in err
    assert not (tmp_path / "runs").exists()


def test_out_pointing_at_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["run", "--detector", "oracle", "--scenes", "1", "--out", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err


class _no_raise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class AirGrasp(Detector):
    """Always grasps empty air 15 cm above the workspace centre: every attempt is 'missed'."""

    name = "air"

    def detect(self, obs):
        cam_T_world = np.linalg.inv(obs.world_T_cam)
        t = cam_T_world[:3, :3] @ np.array([0.5, 0.0, 0.15]) + cam_T_world[:3, 3]
        down = cam_T_world[:3, :3] @ np.array([0.0, 0.0, -1.0])
        side = cam_T_world[:3, :3] @ np.array([0.0, 1.0, 0.0])
        R = np.stack([down, side, np.cross(down, side)], axis=1)
        return GraspSet.from_components(scores=[1.0], widths=[0.05], R=R[None], t=t[None])


def test_vgn_preset_stops_after_two_consecutive_failures(tmp_path):
    from simbench.world.suite import load_suite

    suite = load_suite("vgn_pile")
    assert suite.protocol.consecutive_failures == 2 and suite.track("general").objects == (5,)
    out = tmp_path / "run"
    rc = main(["run", "--detector", f"{__name__}:AirGrasp", "--suite", "vgn_pile", "--track", "general",
               "--scenes", "1", "--trials", "1", "--workers", "1", "--out", str(out)])
    assert rc == 0
    att = pd.read_parquet(out / "attempts.parquet")
    eps = pd.read_parquet(out / "episodes.parquet")
    assert list(att.outcome) == ["missed", "missed"]
    assert eps.end_reason.iloc[0] == "consecutive_failures" and eps.attempts.iloc[0] == 2
