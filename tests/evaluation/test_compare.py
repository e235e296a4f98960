"""``simbench compare``: pairing, paired-bootstrap differences, McNemar, --fail-if-worse.

Run directories are fabricated (parquet tables and a manifest, no simulation).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from simbench.api.records import AttemptRecord, EpisodeRecord
from simbench.cli import main
from simbench.evaluation.compare import CompareError, compare_runs, mcnemar_exact, pair_runs, paired_bootstrap
from simbench.evaluation.tables import attempts_frame, episodes_frame, write_parquet

SUITE = {"name": "ci", "tracks": {"general": {"objects": [4, 6]}, "transparent": {"objects": [4]}}}


def make_run(root: Path, name: str, episodes: list[tuple[str, int, int, int, int, int, int]],
             detector: str = "det", suite: dict | None = None) -> Path:
    """A run directory from (track, scene, trial, seed, n_objects, attempts, successes) rows;
    each success places one object, so the episode is cleared when successes == n_objects."""
    suite = SUITE if suite is None else suite
    out = root / name
    out.mkdir()
    eps, atts = [], []
    for track, scene, trial, seed, n, att, succ in episodes:
        eps.append(EpisodeRecord(track=track, scene=scene, trial=trial, seed=seed, n_objects=n, attempts=att,
                                 successes=succ, cleared=succ == n, lost=0, placed=succ,
                                 end_reason="cleared" if succ == n else "max_attempts"))
        for i in range(att):
            ok = i < succ
            atts.append(AttemptRecord(track=track, scene=scene, trial=trial, attempt=i, detector=detector,
                                      object="o" if ok else "", outcome="success" if ok else "missed", success=ok))
    write_parquet(episodes_frame(eps), out / "episodes.parquet")
    write_parquet(attempts_frame(atts), out / "attempts.parquet")
    manifest = {"detector": detector, "suite": {"name": suite["name"]}, "seed": 0,
                "config": {"hashed": {"suite": suite, "seed": 0}}}
    (out / "manifest.json").write_text(json.dumps(manifest))
    return out


def varied(n_eps: int = 30, seed: int = 0, worse: bool = False) -> list[tuple]:
    """Episodes of two tracks with varied counts; ``worse``: half the successes, nothing cleared."""
    rng = np.random.default_rng(seed)
    rows = []
    for track in ("general", "transparent"):
        for k in range(n_eps):
            n = int(rng.integers(3, 7))
            succ = int(rng.integers(n - 1, n + 1))  # about half the episodes cleared
            att = succ + int(rng.integers(0, 4))
            if worse:
                succ = succ // 2
            rows.append((track, k // 3 + 1, k % 3, 1000 + k, n, att, succ))
    return rows


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(["compare", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_identical_runs_differ_by_zero(tmp_path, capsys):
    a = make_run(tmp_path, "a", varied(), detector="antipodal")
    b = make_run(tmp_path, "b", varied(), detector="antipodal")
    comp = compare_runs(a, b)
    assert [t.track for t in comp.tracks] == ["transparent", "general"]
    for t in comp.tracks:
        assert t.episodes == 30 and (t.b, t.c, t.p) == (0, 0, 1.0)
        for d in t.rates.values():
            assert d.diff == 0.0 and d.lo <= 0.0 <= d.hi
    rc, out, err = run_cli(capsys, str(a), str(b), "--fail-if-worse")
    assert rc == 0 and err == ""
    assert "A: a (antipodal)" in out and "simbench compare: pass" in out


def test_much_worse_run_fails(tmp_path, capsys):
    a = make_run(tmp_path, "a", varied())
    b = make_run(tmp_path, "b", varied(worse=True))
    comp = compare_runs(a, b)
    for t in comp.tracks:
        for name in ("success", "completion", "declutter"):
            d = t.rates[name]
            assert d.diff < 0 and d.lo <= d.diff <= d.hi < 0, (t.track, name, d)
        assert t.c == 0 and t.b > 5 and t.p == pytest.approx(2 * 0.5 ** t.b)
    rc, out, err = run_cli(capsys, str(a), str(b), "--fail-if-worse")
    assert rc == 1
    assert len(err.strip().splitlines()) == 1 and err.startswith("simbench compare: FAIL: B is worse than A")
    rc, _, err = run_cli(capsys, str(a), str(b))  # without the flag it only reports
    assert rc == 0 and err == ""


def test_different_suite_digest_is_usage_error(tmp_path, capsys):
    a = make_run(tmp_path, "a", varied())
    other = {**SUITE, "tracks": {"general": {"objects": [5]}}}
    b = make_run(tmp_path, "b", varied(), suite=other)
    rc, out, err = run_cli(capsys, str(a), str(b))
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("simbench: error: runs do not pair: suite 'ci' configuration differs")
    c = make_run(tmp_path, "c", varied(), suite={**SUITE, "name": "other"})
    with pytest.raises(CompareError, match="runs do not pair: suite 'ci' vs 'other'"):
        pair_runs(a, c)


def test_disjoint_seeds_and_non_runs_are_usage_errors(tmp_path, capsys):
    a = make_run(tmp_path, "a", varied())
    b = make_run(tmp_path, "b", [(t, s, r, seed + 1, n, k, m) for t, s, r, seed, n, k, m in varied()])
    rc, _, err = run_cli(capsys, str(a), str(b))
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "runs do not pair: no common episode keys" in err
    (tmp_path / "empty").mkdir()
    rc, _, err = run_cli(capsys, str(a), str(tmp_path / "empty"))
    assert rc == 2 and "is not a run directory" in err and len(err.strip().splitlines()) == 1


def test_unpaired_episodes_are_dropped_and_counted(tmp_path, capsys):
    rows = varied()
    a = make_run(tmp_path, "a", rows)
    b = make_run(tmp_path, "b", rows[:50])  # the last 10 transparent episodes only in A
    paired = pair_runs(a, b)
    assert (len(paired.table), paired.dropped_a, paired.dropped_b) == (50, 10, 0)
    rc, out, _ = run_cli(capsys, str(a), str(b))
    assert rc == 0 and "left out 10 episode(s) only in A and 0 only in B" in out


def test_output_is_reproducible(tmp_path, capsys):
    a = make_run(tmp_path, "a", varied(seed=1))
    b = make_run(tmp_path, "b", varied(seed=2))
    outs = [run_cli(capsys, str(a), str(b), "--resamples", "500")[1] for _ in range(2)]
    assert outs[0] == outs[1]
    assert run_cli(capsys, str(a), str(b), "--resamples", "500", "--seed", "1")[1] != outs[0]


def test_no_attempts_is_nan_not_zero(tmp_path):
    a = make_run(tmp_path, "a", [("general", 1, t, t, 4, 4, 4) for t in range(5)])
    b = make_run(tmp_path, "b", [("general", 1, t, t, 4, 0, 0) for t in range(5)])  # no_grasp at once
    (t,) = compare_runs(a, b).tracks
    s = t.rates["success"]
    assert s.a == 1.0 and math.isnan(s.b) and math.isnan(s.diff) and math.isnan(s.lo) and math.isnan(s.hi)
    assert t.rates["completion"].diff == -1.0 and (t.b, t.c) == (5, 0)


def test_bootstrap_drops_resamples_without_attempts():
    # Episode 0 has the only attempts of B; resamples that miss it are dropped, not counted as 0.
    idx = np.array([[0, 1], [1, 1], [0, 0]])
    ones = np.ones(2)
    lo, hi = paired_bootstrap(ones, ones, np.array([1.0, 0.0]), np.array([2.0, 0.0]), idx, 0.95)
    assert lo == hi == -0.5


def test_mcnemar_hand_computed(tmp_path):
    # b = 5 (A only), c = 1 (B only): p = 2 * P(X <= 1 | 6, 1/2) = 2 * (1 + 6) / 64 = 0.21875.
    assert mcnemar_exact(5, 1) == pytest.approx(0.21875)
    assert mcnemar_exact(1, 5) == pytest.approx(0.21875)
    assert mcnemar_exact(0, 0) == 1.0
    cleared_a = [1, 1, 1, 1, 1, 1, 0, 1, 0, 0]
    cleared_b = [0, 0, 0, 0, 0, 1, 1, 1, 0, 0]
    ep = lambda cl: [("general", 1, i, i, 3, 4, 3 if c else 2) for i, c in enumerate(cl)]
    a, b = make_run(tmp_path, "a", ep(cleared_a)), make_run(tmp_path, "b", ep(cleared_b))
    (t,) = compare_runs(a, b).tracks
    assert (t.b, t.c) == (5, 1) and t.p == pytest.approx(0.21875)
