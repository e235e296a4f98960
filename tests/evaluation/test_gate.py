"""The regression gate: ``simbench baseline`` / ``simbench check``.

Fabricated run directories test the decisions against a baseline pooled from a healthy run at
11 seeds (the shape of simbench/baselines/antipodal-ci.json): the healthy run passes, and a
detector that always abstains, diverging physics, abstention on half the attempts (success
rate unchanged) and halved completion (success rate and attempts unchanged) fail it; others
test Bonferroni over tests and tracks, incomplete runs and bad input (a format-1 baseline
included). Monte-Carlo A/A checks bound the false-alarm rates of the Fisher test and of the
attempts-per-episode test; two real runs (simulation) show the gate passing a rerun of the
baseline configuration and failing a broken detector. ``ShuffledAntipodal`` is the
deliberately weakened detector of the measurement in results/baselines/README.md
(``PYTHONPATH=tests simbench run --detector test_gate:ShuffledAntipodal ...``).
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from runner_helpers import reference_run, run, tiny_config, write_suite
from scipy.stats import binom, hypergeom

from simbench.api.detector import Detector
from simbench.api.grasps import GraspSet
from simbench.api.records import AttemptRecord, EpisodeRecord, is_counted
from simbench.cli import main
from simbench.detectors.antipodal import AntipodalDetector
from simbench.evaluation.gate import (
    GateError,
    attempts_rate_drop_test,
    check_run,
    load_baseline,
    suite_digest,
    track_counts,
    write_baseline,
)
from simbench.evaluation.metrics import one_sided_drop_test
from simbench.evaluation.tables import attempts_frame, episodes_frame, read_attempts, read_episodes, write_parquet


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


def _episode(track: str, trial: int, outcomes: list[str], n_objects: int = 2, lost: int = 0, seed: int = 0,
             end_reason: str | None = None) -> tuple[EpisodeRecord, list[AttemptRecord]]:
    """One consistent episode: its attempt rows and record (one object placed per success)."""
    rows = [AttemptRecord(track=track, scene=1 + trial // 2, trial=trial % 2, attempt=i + 1, detector="d",
                          object="", outcome=o, success=o == "success") for i, o in enumerate(outcomes)]
    counted = [o for o in outcomes if is_counted(o)]
    ok = counted.count("success")
    if end_reason is None:
        last = outcomes[-1] if outcomes else ""
        end_reason = ("cleared" if ok == n_objects else last if last in ("no_grasp", "sim_error")
                      else "emptied" if ok + lost == n_objects else "max_attempts")
    record = EpisodeRecord(track=track, scene=1 + trial // 2, trial=trial % 2, seed=seed, n_objects=n_objects,
                           attempts=len(counted), successes=ok,
                           cleared=ok == n_objects and end_reason != "sim_error", lost=lost,
                           end_reason=end_reason, placed=ok)
    return record, rows


def _write_run(folder, episodes: list[tuple[EpisodeRecord, list[AttemptRecord]]], failed: list | None = None,
               total: int | None = None, seed: int = 0, detector: str = "d"):
    """A run directory as ``simbench run`` leaves it: the two tables and a manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    write_parquet(attempts_frame([a for _, rows in episodes for a in rows]), folder / "attempts.parquet")
    write_parquet(episodes_frame([e for e, _ in episodes]), folder / "episodes.parquet")
    status = {"episodes_total": total or len(episodes), "episodes_done": len(episodes),
              "episodes_failed": failed or []}
    config = {"hashed": {"detector": detector, "seed": seed, "suite": {"name": "s"}}}
    (folder / "manifest.json").write_text(json.dumps({"detector": detector, "suite": {"name": "s"}, "seed": seed,
                                                      "config": config, "status": status}))
    return folder


def _fake_run(folder, counts: dict[str, tuple[int, int]], failed: list | None = None, total: int | None = None,
              seed: int = 0, detector: str = "d"):
    """A run directory whose tracks have (successes, attempts), two attempts per 2-object episode."""
    episodes = []
    for track, (k, n) in counts.items():
        outcomes = ["success"] * k + ["missed"] * (n - k)
        episodes += [_episode(track, e // 2, outcomes[e:e + 2]) for e in range(0, n, 2)]
    return _write_run(folder, episodes, failed=failed, total=total, seed=seed, detector=detector)


# A healthy run of the CI shape: 8 episodes per track of 3 objects.
S, M, SL = "success", "missed", "slipped"
GENERAL = [[S, S, S]] * 6 + [[M, S, S, S]] * 2  # 24/26 = 92 %, every episode cleared
TRANSPARENT = [[S, M, SL, S, M]] * 6 + [[S, M, S, M, S]] * 2  # 18/40 = 45 %, 2 of 8 cleared


def _healthy(folder, seed: int = 0, general=GENERAL, transparent=TRANSPARENT, general_lost=0, **kw):
    eps = [_episode("transparent", t, o, n_objects=3, seed=seed) for t, o in enumerate(transparent)]
    eps += [_episode("general", t, o, n_objects=3, seed=seed, lost=general_lost if len(o) == 2 else 0)
            for t, o in enumerate(general)]
    return _write_run(folder, eps, seed=seed, **kw)


@pytest.fixture
def ci_baseline(tmp_path):
    """The healthy run at seeds 0..10 pooled, as experiments/make_antipodal_ci.sh pools them."""
    runs = [_healthy(tmp_path / f"seed{s}", seed=s) for s in range(11)]
    write_baseline(runs, tmp_path / "ci.json")
    return tmp_path / "ci.json"


def _check(run_dir, baseline, capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    rc = main(["check", str(run_dir), "--baseline", str(baseline)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_baseline_format_2_has_the_pooled_counts(ci_baseline):
    data = load_baseline(ci_baseline)
    assert data["format"] == "simbench-baseline/2" and data["run"]["runs"] == 11
    assert data["tracks"]["general"] == {"successes": 264, "attempts": 286, "episodes": 88, "cleared": 88,
                                         "placed": 264, "objects": 264, "sim_error_episodes": 0}
    assert data["tracks"]["transparent"] == {"successes": 198, "attempts": 440, "episodes": 88, "cleared": 22,
                                             "placed": 198, "objects": 264, "sim_error_episodes": 0}


def test_a_format_1_baseline_is_refused_with_the_way_to_renew_it(tmp_path, capsys):
    base = _fake_run(tmp_path / "base", {"general": (10, 20)})
    old = {"format": "simbench-baseline/1", "run": {}, "tracks": {"general": {"successes": 10, "attempts": 20}}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert main(["check", str(base), "--baseline", str(tmp_path / "old.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simbench-baseline/1" in err
    assert "regenerate it with experiments/make_antipodal_ci.sh" in err
    with pytest.raises(GateError, match="make_antipodal_ci.sh"):
        load_baseline(tmp_path / "old.json")


def test_the_healthy_run_and_a_rerun_like_copy_pass(tmp_path, ci_baseline, capsys):
    rc, out, err = _check(tmp_path / "seed0", ci_baseline, capsys)
    assert rc == 0 and err == "" and "simbench check: pass: no sim_error" in out
    assert out.count("\npass ") + out.startswith("pass ") == 2 * 5 and "FAIL" not in out
    # Another seed: one transparent success fewer, one general miss more.
    rerun = _healthy(tmp_path / "seed11", seed=11, transparent=[[M, M, SL, S, M]] + TRANSPARENT[1:],
                     general=GENERAL[:5] + [[M, S, S, S]] * 3)
    rc, out, _ = _check(rerun, ci_baseline, capsys)
    assert rc == 0 and "FAIL" not in out


def _assert_fails(rc: int, err: str, starts: str) -> None:
    assert rc == 1 and err.count("\n") == 1, err
    assert err.startswith(f"simbench check: FAIL: {starts}"), err


def test_abstaining_on_every_scene_fails(tmp_path, ci_baseline, capsys):
    # Every episode: the detector returns no grasps, nothing is counted, the success rate is undefined.
    eps = [_episode(track, t, ["no_grasp"], n_objects=3) for track in ("transparent", "general") for t in range(8)]
    assert all(e.attempts == 0 and e.end_reason == "no_grasp" for e, _ in eps)
    rc, out, err = _check(_write_run(tmp_path / "abstain", eps), ci_baseline, capsys)
    _assert_fails(rc, err, "transparent counted attempts per episode 0.00 (0/8) is significantly below")
    assert "pass transparent success rate" in out and "pass general success rate" in out  # 0/0: p = 1
    assert "FAIL general counted attempts per episode" in out and "FAIL general completion" in out


def test_diverging_physics_fails_whatever_the_counts(tmp_path, ci_baseline, capsys):
    eps = [_episode(track, t, ["sim_error"], n_objects=3) for track in ("transparent", "general") for t in range(8)]
    assert all(e.end_reason == "sim_error" for e, _ in eps)
    rc, out, err = _check(_write_run(tmp_path / "diverged", eps), ci_baseline, capsys)
    _assert_fails(rc, err, "transparent physics diverged: 8 sim_error episode(s), 8 sim_error attempt(s)")
    assert "FAIL general physics diverged" in out
    # One sim_error episode in an otherwise healthy run is enough (diverged outside an attempt, or
    # in one), and so is a sim_error attempt row alone.
    healthy = [_episode("transparent", t, o, n_objects=3) for t, o in enumerate(TRANSPARENT)]
    healthy += [_episode("general", t, o, n_objects=3) for t, o in enumerate(GENERAL)]
    one_episode = healthy[:-1] + [_episode("general", 7, [M, S, S, S], n_objects=3, end_reason="sim_error")]
    rc, _, err = _check(_write_run(tmp_path / "one", one_episode), ci_baseline, capsys)
    _assert_fails(rc, err, "general physics diverged: 1 sim_error episode(s), 0 sim_error attempt(s)")
    one_attempt = healthy[:-1] + [_episode("general", 7, [M, S, S, "sim_error"], n_objects=3)]
    rc, _, err = _check(_write_run(tmp_path / "two", one_attempt), ci_baseline, capsys)
    _assert_fails(rc, err, "general physics diverged: 1 sim_error episode(s), 1 sim_error attempt(s)")
    row_only = healthy[:-1] + [_episode("general", 7, [M, S, S, "sim_error"], n_objects=3, end_reason="max_attempts")]
    rc, _, err = _check(_write_run(tmp_path / "three", row_only), ci_baseline, capsys)
    _assert_fails(rc, err, "general physics diverged: 0 sim_error episode(s), 1 sim_error attempt(s)")


def _halved(episodes: list[list[str]]) -> list[list[str]]:
    """Each episode's first half of attempts (alternately rounded down and up), then no_grasp."""
    return [o[:(len(o) + i % 2) // 2] + ["no_grasp"] for i, o in enumerate(episodes)]


def test_abstaining_on_half_the_attempts_fails(tmp_path, ci_baseline, capsys):
    run_dir = _healthy(tmp_path / "half", transparent=_halved(TRANSPARENT), general=_halved(GENERAL))
    counts = track_counts(read_attempts(run_dir / "attempts.parquet"), read_episodes(run_dir / "episodes.parquet"))
    assert counts["transparent"]["attempts"] == 20 and counts["general"]["attempts"] == 13  # half of 40 and 26
    rc, out, err = _check(run_dir, ci_baseline, capsys)
    _assert_fails(rc, err, "transparent counted attempts per episode 2.50 (20/8) is significantly below "
                           "baseline 5.00 (440/88)")
    # The success rate of the attempts it does make is unchanged: that test alone would pass.
    assert "pass transparent success rate" in out and "pass general success rate" in out


def test_halved_completion_fails(tmp_path, ci_baseline, capsys):
    # Half the general episodes lose their last object off the table after two successes: the success
    # rate and the attempts per episode stay (20/22 = 91 %, 2.75 per episode), completion halves.
    general = [[S, S, S]] * 2 + [[M, S, S, S]] * 2 + [[S, S]] * 4
    run_dir = _healthy(tmp_path / "half-cleared", general=general, general_lost=1)
    rc, out, err = _check(run_dir, ci_baseline, capsys)
    _assert_fails(rc, err, "general completion 50.0% (4/8) is significantly below baseline 100.0% (88/88)")
    assert "pass general success rate" in out and "pass general counted attempts per episode" in out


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


def test_alpha_is_split_over_the_tests_of_the_tracks(tmp_path):
    base = _fake_run(tmp_path / "base", {"transparent": (40, 60), "general": (50, 60)})
    write_baseline(base, tmp_path / "b.json")
    # General's success rate drops to a p between alpha / 8 and alpha / 4 (4 tests, 2 tracks):
    # significant at twice the family-wise level only.
    k = next(k for k in range(50, 0, -1) if 0.05 / 8 <= one_sided_drop_test(k, 60, 50, 60) < 0.05 / 4)
    run_dir = _fake_run(tmp_path / "run", {"transparent": (40, 60), "general": (k, 60)})
    assert not check_run(run_dir, tmp_path / "b.json", alpha=0.05).failed
    result = check_run(run_dir, tmp_path / "b.json", alpha=0.10)
    assert result.failed and result.reason.startswith("general success rate") and "alpha = 0.0125" in result.reason
    assert len(result.lines) == 2 * 5  # physics + 4 tests per track


def test_a_baseline_pools_runs_that_differ_only_in_seed(tmp_path, capsys):
    a = _fake_run(tmp_path / "a", {"general": (10, 20)}, seed=1)
    b = _fake_run(tmp_path / "b", {"general": (15, 20)}, seed=2)
    assert main(["baseline", str(a), str(b), "--out", str(tmp_path / "pool.json")]) == 0
    pooled = json.loads((tmp_path / "pool.json").read_text())
    assert pooled["tracks"]["general"]["successes"] == 25 and pooled["tracks"]["general"]["attempts"] == 40
    assert pooled["tracks"]["general"]["episodes"] == 20 and pooled["tracks"]["general"]["objects"] == 40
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
    ["check", "{tmp}/base", "--baseline", "{tmp}/partial.json"],
    ["baseline", "{tmp}/nope", "--out", "{tmp}/x.json"],
])
def test_bad_gate_input_is_one_line_and_exit_2(tmp_path, capsys, argv):
    base = _fake_run(tmp_path / "base", {"general": (10, 20)})
    _fake_run(tmp_path / "other", {"transparent": (10, 20)})
    write_baseline(base, tmp_path / "b.json")
    partial = json.loads((tmp_path / "b.json").read_text())
    del partial["tracks"]["general"]["placed"]
    (tmp_path / "partial.json").write_text(json.dumps(partial))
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


def test_attempts_rate_test():
    assert attempts_rate_drop_test(5, 8, 0, 88) == 1.0 and attempts_rate_drop_test(0, 8, 0, 88) == 1.0
    assert attempts_rate_drop_test(0, 8, 32, 8) == pytest.approx(0.5 ** 32)  # each attempt: run or base, 1/2
    assert attempts_rate_drop_test(40, 8, 440, 88) > 0.5  # equal rates
    assert attempts_rate_drop_test(32, 8, 32, 8) == pytest.approx(binom.cdf(32, 64, 0.5))
    with pytest.raises(ValueError):
        attempts_rate_drop_test(-1, 8, 3, 8)


def test_false_alarm_rate_of_the_attempts_test_is_at_most_alpha():
    """A/A by Monte Carlo: both sides' attempts per episode drawn from one law, Poisson (where the
    conditional test is exact up to discreteness) and bounded (fewer than max_attempts per episode,
    the harness's case: under-dispersed, so the test is conservative)."""
    rng = np.random.default_rng(1)
    reps, alpha = 4000, 0.05
    for law, rate, e_base, e_run in (("poisson", 3.25, 88, 8), ("poisson", 5.0, 8, 8), ("poisson", 1.0, 40, 20),
                                     ("bounded", 0.65, 88, 8), ("bounded", 0.9, 16, 8), ("bounded", 0.5, 8, 8)):
        if law == "poisson":
            a_base, a_run = rng.poisson(rate * e_base, reps), rng.poisson(rate * e_run, reps)
        else:  # each of 5 possible attempts of an episode is made with probability ``rate``
            a_base, a_run = rng.binomial(5 * e_base, rate, reps), rng.binomial(5 * e_run, rate, reps)
        pv = binom.cdf(a_run, a_run + a_base, e_run / (e_run + e_base))
        assert np.isclose(pv[0], attempts_rate_drop_test(int(a_run[0]), e_run, int(a_base[0]), e_base))
        far = float(np.mean(pv < alpha))
        assert far <= alpha, (law, rate, e_base, e_run, far)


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


def test_a_baseline_of_an_empty_run_is_refused(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    write_parquet(attempts_frame([]), empty / "attempts.parquet")
    write_parquet(episodes_frame([]), empty / "episodes.parquet")
    (empty / "manifest.json").write_text(json.dumps({"episodes_total": 0, "sessions": []}))
    with pytest.raises(GateError, match="has no episodes"):
        write_baseline([empty], tmp_path / "b.json")


def test_a_changed_suite_needs_allow_suite_change(tmp_path, capsys):
    """A run whose suite content differs from the baseline's is refused in one line (exit 2);
    ``--allow-suite-change`` compares anyway and says so."""
    ref = reference_run()
    assert main(["baseline", str(ref), "--out", str(tmp_path / "b.json")]) == 0
    changed = tmp_path / "changed"
    shutil.copytree(ref, changed)
    manifest = json.loads((changed / "manifest.json").read_text())
    manifest["config"]["hashed"]["suite"]["protocol"]["max_attempts_factor"] = 2.0  # another suite file
    (changed / "manifest.json").write_text(json.dumps(manifest))
    capsys.readouterr()
    assert main(["check", str(changed), "--baseline", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not the baseline's" in err and "--allow-suite-change" in err
    assert main(["check", str(changed), "--baseline", str(tmp_path / "b.json"), "--allow-suite-change"]) == 0
    assert "note: run and baseline differ in suite_config_hash" in capsys.readouterr().out


def test_the_suite_digest_is_content_not_prose():
    """Rewording a suite's description keeps its digest (runs still pair and gate); any setting changes it."""
    manifest = json.loads((reference_run() / "manifest.json").read_text())
    reworded = json.loads(json.dumps(manifest))
    reworded["config"]["hashed"]["suite"]["description"] = "the same suite, described anew"
    assert suite_digest(reworded) == suite_digest(manifest) is not None
    wider = json.loads(json.dumps(manifest))
    wider["config"]["hashed"]["suite"]["table"]["size"][0] += 0.1
    assert suite_digest(wider) != suite_digest(manifest)
