"""Fault isolation: a detector that raises, returns NaN or sleeps past the timeout; physics
divergence; a worker that dies (retried once, then failed). The run always completes and
its counts are right. The detectors below run inside the worker processes (spawned workers
import this module by its ``test_faults:Class`` spec)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import mujoco
import numpy as np
from runner_helpers import run, tables, tiny_config, write_suite

from simbench.api.detector import Detector
from simbench.api.grasps import GraspSet
from simbench.world.suite import parse_suite
from simbench.world.trial import trial_seeds

FOUR_ATTEMPTS = """
[suite]
name = "tiny4"
[protocol]
max_attempts_factor = 2.0
[tracks.general]
objects = [2]
materials = { general = 1.0 }
"""
TOP_DOWN = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)


def _trial_of_seed(suite_text: str, trials: int) -> dict[int, int]:
    """Detector seed -> trial, so a detector knows which trial it plays (reset gets the seed)."""
    import tomllib

    suite = parse_suite(tomllib.loads(suite_text))
    return {trial_seeds(suite, "general", 1, t, 0).detector: t for t in range(trials)}


def _centre_grasp(obs) -> GraspSet:
    v, u = np.unravel_index(np.argmin(np.where(obs.depth > 0, obs.depth, np.inf)), obs.depth.shape)
    t = float(obs.depth[v, u]) * np.linalg.inv(obs.K) @ np.array([u, v, 1.0])
    t[2] += 0.015
    return GraspSet.from_components(scores=[1.0], widths=[0.08], R=TOP_DOWN[None], t=t[None])


class FlakyDetector(Detector):
    """Per episode: raises, returns NaN, sleeps past the timeout, then a valid grasp (the three
    errors come first so the counts do not depend on what the physics does with the grasp)."""

    name = "flaky"

    def reset(self, seed: int) -> None:
        self.calls = 0

    def detect(self, obs):
        self.calls += 1
        kind = self.calls % 4
        if kind == 1:
            raise RuntimeError("flaky detector failed")
        if kind == 2:
            return GraspSet.from_components(scores=[np.nan], widths=[0.05], R=TOP_DOWN[None], t=[[0, 0, 0.4]])
        if kind == 3:
            time.sleep(1.5)  # past the 0.5 s timeout; the abandoned thread finishes later
        return _centre_grasp(obs)


def test_raising_nan_and_slow_detectors_are_attempt_outcomes(tmp_path):
    cfg = tiny_config(write_suite(tmp_path, FOUR_ATTEMPTS), detector="test_faults:FlakyDetector", scenes=1,
                      trials=2, detect_timeout=0.5)
    result = run(cfg, tmp_path / "run", workers=2)
    assert result.finished == 2 and not result.failures
    att, eps = tables(tmp_path / "run")
    errors = att[att.outcome == "detector_error"]
    assert len(errors) == 2 * 3 and (eps.attempts == 4).all()
    assert sorted(errors.attempt.unique()) == [1, 2, 3]
    assert errors[errors.attempt == 1].error.str.startswith("RuntimeError: flaky detector failed").all()
    assert errors[errors.attempt == 2].error.str.startswith("invalid grasps").all()
    assert errors[errors.attempt == 3].error.str.startswith("timeout: detect() ran past 0.5 s").all()
    assert (att[att.outcome != "detector_error"].error == "").all()
    assert "detector_error attempts 6 (raised 2, invalid 2, timeout 2)" in result.health


_DIVERGE = _trial_of_seed(FOUR_ATTEMPTS, 2)
_FAULT: dict = {}


class DivergingDetector(Detector):
    """Valid grasps; trial 0's physics blows up mid-grasp (a huge applied force: MuJoCo's
    bad-acceleration warning, caught by the executor), trial 1 gets a bad-velocity warning
    between attempts (the executor counts warnings from its attempt's start; the runner's
    end-of-episode check catches it: divergence outside an attempt)."""

    name = "diverging"

    def reset(self, seed: int) -> None:  # called in the workers only: never patch the test process
        _install_physics_faults()
        _FAULT["trial"] = _DIVERGE[seed]

    def detect(self, obs):
        if _FAULT["trial"] == 1:
            _FAULT["data"].warning[mujoco.mjtWarning.mjWARN_BADQVEL].number += 1
        return _centre_grasp(obs)


def _install_physics_faults() -> None:
    if _FAULT.get("installed"):
        return
    from simbench.control.executor import PickPlaceExecutor
    from simbench.harness import episode

    physics, observe = PickPlaceExecutor._physics, episode.observe

    def faulty_physics(self, data, q_from=None, q_to=None):
        physics(self, data, q_from, q_to)
        if _FAULT["trial"] == 0:
            data.qfrc_applied[0] = 1e30  # cleared by the next trial's reset

    def observing(rt, *args, **kwargs):
        _FAULT["data"] = rt.data
        return observe(rt, *args, **kwargs)

    PickPlaceExecutor._physics = faulty_physics
    episode.observe = observing
    _FAULT["installed"] = True


def test_physics_divergence_is_a_sim_error_episode(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the workers' working directory
    cfg = tiny_config(write_suite(tmp_path, FOUR_ATTEMPTS), detector="test_faults:DivergingDetector", scenes=1,
                      trials=2)
    result = run(cfg, tmp_path / "run", workers=2)
    assert result.finished == 2 and not result.failures
    att, eps = tables(tmp_path / "run")
    assert list(eps.end_reason) == ["sim_error", "sim_error"] and not eps.cleared.any()
    assert list(att[att.trial == 0].outcome) == ["sim_error"] and eps.attempts.iloc[0] == 0  # not counted
    assert "sim_error" not in set(att[att.trial == 1].outcome)  # its attempts ran; the episode is flagged
    assert "sim_error episodes 2" in result.health


_DEATHS = _trial_of_seed(FOUR_ATTEMPTS, 3)


class DyingDetector(Detector):
    """Kills its worker process: always in trial 1, only the first time in trial 2."""

    name = "dying"

    def reset(self, seed: int) -> None:
        self.trial = _DEATHS[seed]

    def detect(self, obs):
        marker = Path(os.environ["SIMBENCH_TEST_MARKER"])
        if self.trial == 1 or (self.trial == 2 and not marker.exists()):
            if self.trial == 2:
                marker.write_text("died once")
            os._exit(3)
        return _centre_grasp(obs)


def test_a_dying_worker_is_retried_once_then_recorded_as_failed(tmp_path, monkeypatch):
    monkeypatch.setenv("SIMBENCH_TEST_MARKER", str(tmp_path / "marker"))
    cfg = tiny_config(write_suite(tmp_path, FOUR_ATTEMPTS), detector="test_faults:DyingDetector", scenes=1,
                      trials=3)
    out = tmp_path / "run"
    result = run(cfg, out, workers=2)
    assert result.finished == 2 and [f.key for f in result.failures] == [("general", 1, 1)]
    assert result.failures[0].tries == 2 and "exit code 3" in result.failures[0].error
    assert result.stats.worker_deaths == 3 and result.stats.retried == 2
    _, eps = tables(out)
    assert list(eps.trial) == [0, 2]
    assert "worker deaths 3 (episodes retried 2); failed episodes 1" in result.health
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"]["episodes_failed"] == [["general", 1, 1]]
