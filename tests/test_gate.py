"""The regression gate: ``simbench baseline`` / ``simbench check``.

Synthetic run directories test the decisions (pass, significant drop, Bonferroni over
tracks, incomplete runs, bad input); a Monte-Carlo A/A check bounds the false-alarm rate of
the test itself; two real runs show the gate passing a rerun of the baseline configuration
and failing a broken detector. ``ShuffledAntipodal`` is the deliberately weakened detector
of the issue's measurement (``PYTHONPATH=tests simbench run --detector
test_gate:ShuffledAntipodal ...``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from runner_helpers import run, tiny_config, write_suite
from scipy.stats import hypergeom

from simbench.cli import main
from simbench.detectors.antipodal import AntipodalDetector
from simbench.detectors.base import Detector
from simbench.gate import check_run, write_baseline
from simbench.grasps import GraspSet
from simbench.metrics import one_sided_drop_test
from simbench.records import (
    AttemptRecord,
    EpisodeRecord,
    attempts_frame,
    episodes_frame,
    write_parquet,
)


class ShuffledAntipodal(AntipodalDetector):
    """``antipodal`` with its scores shuffled (seeded per episode): same grasps, no ranking."""

    name = "antipodal_shuffled"

    def reset(self, seed: int) -> None:
        super().reset(seed)
        self._shuffle = np.random.default_rng([seed, 7])

    def detect(self, obs):
        grasps = super().detect(obs)
        arr = grasps.array.copy()
        arr[:, 0] = self._shuffle.permutation(arr[:, 0])
        return GraspSet.from_array(arr)


class InvertedAntipodal(AntipodalDetector):
    """``antipodal`` ranking its grasps worst first (score 1 - score)."""

    name = "antipodal_inverted"

    def detect(self, obs):
        arr = super().detect(obs).array.copy()
        arr[:, 0] = 1.0 - arr[:, 0]
        return GraspSet.from_array(arr)


class OffsetAntipodal(AntipodalDetector):
    """``antipodal`` with a 1.5 cm error along each grasp's closing axis (a calibration bug)."""

    name = "antipodal_offset"

    def detect(self, obs):
        arr = super().detect(obs).array.copy()
        closing = arr[:, 4:13].reshape(-1, 3, 3)[:, :, 1]  # R's y column, camera frame
        arr[:, 13:16] += 0.015 * closing
        return GraspSet.from_array(arr)


class AboveDetector(Detector):
    """The README's top-down grasp aimed 12 cm above the object: it closes on air."""

    name = "above"

    def detect(self, obs):
        v, u = np.unravel_index(np.argmin(np.where(obs.depth > 0, obs.depth, np.inf)), obs.depth.shape)
        t = float(obs.depth[v, u]) * np.linalg.inv(obs.K) @ np.array([u, v, 1.0])
        t[2] -= 0.12
        R = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)
        return GraspSet.from_components(scores=[1.0], widths=[0.08], R=R[None], t=t[None])


def _fake_run(folder, counts: dict[str, tuple[int, int]], failed: list | None = None, total: int | None = None,
              seed: int = 0, detector: str = "d"):
    """A run directory whose tracks have (successes, attempts), two attempts per episode."""
    folder.mkdir(parents=True, exist_ok=True)
    attempts, episodes = [], []
    for track, (k, n) in counts.items():
        outcomes = ["success"] * k + ["missed"] * (n - k)
        for e in range(0, n, 2):
            chunk = outcomes[e:e + 2]
            for i, o in enumerate(chunk):
                attempts.append(AttemptRecord(track=track, scene=1, trial=e // 2, attempt=i + 1, detector="d",
                                              object="", outcome=o, success=o == "success"))
            ok = chunk.count("success")
            episodes.append(EpisodeRecord(track=track, scene=1, trial=e // 2, seed=0, n_objects=2,
                                          attempts=len(chunk), successes=ok, cleared=ok == 2, lost=0,
                                          end_reason="cleared" if ok == 2 else "max_attempts"))
    write_parquet(attempts_frame(attempts), folder / "attempts.parquet")
    write_parquet(episodes_frame(episodes), folder / "episodes.parquet")
    status = {"episodes_total": total or len(episodes), "episodes_failed": failed or []}
    config = {"hashed": {"detector": detector, "seed": seed, "suite": {"name": "s"}}}
    (folder / "manifest.json").write_text(json.dumps({"detector": detector, "suite": {"name": "s"}, "seed": seed,
                                                      "config": config, "status": status}))
    return folder


def test_check_passes_an_equal_run_and_fails_a_significant_drop(tmp_path, capsys):
    base = _fake_run(tmp_path / "base", {"transparent": (40, 60), "general": (50, 60)})
    assert main(["baseline", str(base), "--out", str(tmp_path / "b.json")]) == 0
    assert main(["check", str(base), "--baseline", str(tmp_path / "b.json")]) == 0
    assert "simbench check: pass" in capsys.readouterr().out
    worse = _fake_run(tmp_path / "worse", {"transparent": (40, 60), "general": (30, 60)})
    assert main(["check", str(worse), "--baseline", str(tmp_path / "b.json")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("simbench check: FAIL: general success rate 50.0% (30/60)")
    assert "significantly below baseline 83.3% (50/60)" in err


def test_alpha_is_split_over_the_tracks(tmp_path):
    base = _fake_run(tmp_path / "base", {"transparent": (40, 60), "general": (50, 60)})
    write_baseline(base, tmp_path / "b.json")
    # General drops to a p between alpha/2 and alpha: significant for one track, not for the gate.
    k = next(k for k in range(50, 0, -1) if 0.025 <= one_sided_drop_test(k, 60, 50, 60) < 0.05)
    run_dir = _fake_run(tmp_path / "run", {"transparent": (40, 60), "general": (k, 60)})
    assert not check_run(run_dir, tmp_path / "b.json", alpha=0.05).failed
    assert check_run(run_dir, tmp_path / "b.json", alpha=0.10).failed


def test_a_baseline_pools_runs_that_differ_only_in_seed(tmp_path, capsys):
    a = _fake_run(tmp_path / "a", {"general": (10, 20)}, seed=1)
    b = _fake_run(tmp_path / "b", {"general": (15, 20)}, seed=2)
    assert main(["baseline", str(a), str(b), "--out", str(tmp_path / "pool.json")]) == 0
    pooled = json.loads((tmp_path / "pool.json").read_text())
    assert pooled["tracks"]["general"]["successes"] == 25 and pooled["tracks"]["general"]["attempts"] == 40
    assert pooled["run"]["seed"] == [1, 2] and pooled["run"]["runs"] == 2
    other = _fake_run(tmp_path / "c", {"general": (15, 20)}, seed=3, detector="e")
    assert main(["baseline", str(a), str(other), "--out", str(tmp_path / "bad.json")]) == 2
    assert "only the seed may differ" in capsys.readouterr().err and not (tmp_path / "bad.json").exists()


def test_an_incomplete_run_fails_the_gate(tmp_path, capsys):
    base = _fake_run(tmp_path / "base", {"general": (10, 20)})
    write_baseline(base, tmp_path / "b.json")
    short = _fake_run(tmp_path / "short", {"general": (10, 20)}, failed=[["general", 1, 3]], total=11)
    assert main(["check", str(short), "--baseline", str(tmp_path / "b.json")]) == 1
    assert "run incomplete: 1 episode(s) failed" in capsys.readouterr().err
    with pytest.raises(Exception, match="failed or missing episodes"):
        write_baseline(short, tmp_path / "c.json")


@pytest.mark.parametrize("argv", [
    ["check", "{tmp}/nope", "--baseline", "{tmp}/b.json"],
    ["check", "{tmp}/base", "--baseline", "{tmp}/missing.json"],
    ["check", "{tmp}/base", "--baseline", "{tmp}/base/manifest.json"],
    ["check", "{tmp}/base", "--baseline", "{tmp}/b.json", "--alpha", "1.5"],
    ["check", "{tmp}/other", "--baseline", "{tmp}/b.json"],
    ["baseline", "{tmp}/nope", "--out", "{tmp}/x.json"],
])
def test_bad_gate_input_is_one_line_and_exit_2(tmp_path, capsys, argv):
    base = _fake_run(tmp_path / "base", {"general": (10, 20)})
    _fake_run(tmp_path / "other", {"transparent": (10, 20)})
    write_baseline(base, tmp_path / "b.json")
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("simbench: error:")
    assert not (tmp_path / "x.json").exists()


def test_false_alarm_rate_of_the_test_is_at_most_alpha():
    """A/A by Monte Carlo: baseline and run drawn from the same success probability."""
    rng = np.random.default_rng(0)
    reps, alpha = 4000, 0.05
    for p, n_base, n_run in ((0.8, 60, 30), (0.5, 40, 40), (0.9, 100, 50), (0.4, 25, 25)):
        k_base, k_run = rng.binomial(n_base, p, reps), rng.binomial(n_run, p, reps)
        # Fisher's one-sided p-value is the hypergeometric CDF of the run's successes.
        pv = hypergeom.cdf(k_run, n_base + n_run, k_base + k_run, n_run)
        assert np.isclose(pv[0], one_sided_drop_test(int(k_run[0]), n_run, int(k_base[0]), n_base))
        far = float(np.mean(pv < alpha))
        assert far <= alpha, (p, n_base, n_run, far)


def test_gate_passes_a_rerun_and_fails_a_broken_detector(tmp_path, capsys):
    # The oracle (ground-truth grasps) is the baseline: near 100 % here, so 8 attempts of a
    # detector that always misses are a significant drop whatever the physics does in detail.
    suite = write_suite(tmp_path)
    ref = tmp_path / "oracle"
    run(tiny_config(suite, detector="oracle"), ref, workers=2)
    assert main(["baseline", str(ref), "--out", str(tmp_path / "b.json")]) == 0
    assert main(["check", str(ref), "--baseline", str(tmp_path / "b.json")]) == 0  # reruns are identical
    broken = tmp_path / "broken"
    run(tiny_config(suite, detector="test_gate:AboveDetector"), broken, workers=2)
    capsys.readouterr()
    assert main(["check", str(broken), "--baseline", str(tmp_path / "b.json")]) == 1
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "FAIL: general success rate 0.0%" in captured.err
    assert "note: run and baseline differ in detector" in captured.out
