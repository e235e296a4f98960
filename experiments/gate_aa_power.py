"""A/A false-alarm rate and power of `simbench check`, from many seeds of the CI configuration.

    python experiments/gate_aa_power.py runs/ci_aa/seed* [--draws 400] [--out FILE.md]

Each RUN is `antipodal` on `simbench/scenes/ci.toml` (4 scenes x 2 trials per track)
with its own seed. A CI run of size m (m seeds' worth of episodes: `--trials 2m`) is
emulated by pooling m of those runs: every episode of the suite is a function of (scene,
trial, seed), so m two-trial runs of other seeds are distributed exactly as one 2m-trial run.

- **A/A**: such a pooled "run" against the baseline pooled from all the *other* seeds, through
  the gate's own tests (`simbench.evaluation.gate.track_tests`, alpha / (4 x tracks) each). m = 1 uses
  each seed once (leave-one-out); larger m draws random m-subsets (`--draws`, seeded).
- **Power**: the same draws with a drop of d points injected on one track: every success of
  that track turns into a failure with probability d / p (p = the baseline's success rate),
  which also un-places its object and un-clears its episode. Power = share of draws the gate
  fails (any of its tests), and of the success-rate test alone.

The episodes of one run are not independent of each other (shared scenes), and the random
subsets overlap, so the A/A rate's Wilson interval below is indicative.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from simbench.evaluation.gate import TESTS_PER_TRACK, track_tests
from simbench.evaluation.metrics import TRACK_ORDER, wilson_interval
from simbench.evaluation.tables import read_episodes

KEYS = ("successes", "attempts", "cleared", "placed", "n_objects")


def load(dirs: list[Path]) -> dict[str, np.ndarray]:
    """Per track an array (runs, episodes, KEYS) of per-episode counts."""
    per_track: dict[str, list[np.ndarray]] = {}
    for d in dirs:
        eps = read_episodes(d / "episodes.parquet").sort_values(["track", "scene", "trial"])
        for track, rows in eps.groupby("track", sort=False):
            per_track.setdefault(str(track), []).append(rows[list(KEYS)].to_numpy(dtype=np.int64))
    full = max(len(a) for v in per_track.values() for a in v)
    keep = [all(len(v[i]) == full for v in per_track.values()) for i in range(len(dirs))]
    if not all(keep):
        print("left out (incomplete): " + " ".join(str(d) for d, k in zip(dirs, keep) if not k), file=sys.stderr)
    order = sorted(per_track, key=lambda t: TRACK_ORDER.index(t) if t in TRACK_ORDER else len(TRACK_ORDER))
    return {t: np.stack([a for a, k in zip(per_track[t], keep) if k]) for t in order}


def counts(ep: np.ndarray) -> dict[str, int]:
    s = ep.reshape(-1, len(KEYS)).sum(axis=0)
    return {"successes": int(s[0]), "attempts": int(s[1]), "episodes": int(ep.reshape(-1, len(KEYS)).shape[0]),
            "cleared": int(s[2]), "placed": int(s[3]), "objects": int(s[4]), "sim_error_episodes": 0}


def thin(ep: np.ndarray, q: float, rng: np.random.Generator) -> np.ndarray:
    """Each success fails with probability q: fewer successes and placed objects, no clear."""
    ep = ep.copy()
    lost = rng.binomial(ep[..., 0], min(max(q, 0.0), 1.0))
    ep[..., 0] -= lost
    ep[..., 3] -= lost
    ep[..., 2] = np.where(lost > 0, 0, ep[..., 2])
    return ep


def gate(run: dict[str, np.ndarray], base: dict[str, np.ndarray], alpha: float) -> tuple[bool, dict[str, bool]]:
    """(any test failed, per track: success test failed)."""
    per_test = alpha / (TESTS_PER_TRACK * len(base))
    any_fail, success_fail = False, {}
    for track in base:
        results = track_tests(track, counts(run[track]), counts(base[track]), per_test)
        any_fail |= any(r.failed for r in results)
        success_fail[track] = results[0].failed
    return any_fail, success_fail


def subsets(n: int, m: int, draws: int, rng: np.random.Generator) -> list[tuple[int, ...]]:
    if m == 1:
        return [(i,) for i in range(n)]
    every = list(itertools.combinations(range(n), m))
    if len(every) <= draws:
        return every
    return [every[i] for i in rng.choice(len(every), size=draws, replace=False)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--sizes", default="1,2,3,4", help="CI run sizes m to evaluate (x 2 trials)")
    ap.add_argument("--drops", default="0.10,0.15,0.20", help="injected success-rate drops (fractions)")
    ap.add_argument("--draws", type=int, default=400)
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    data = load([d for d in args.runs if (d / "episodes.parquet").is_file()])
    n = next(iter(data.values())).shape[0]
    rng = np.random.default_rng(args.seed)
    rates = {t: counts(a)["successes"] / counts(a)["attempts"] for t, a in data.items()}
    print(f"{n} runs; pooled success rate " + ", ".join(f"{t} {r:.3f}" for t, r in rates.items()))
    print("attempts per run (mean): " + ", ".join(
        f"{t} {a[..., 1].sum() / n:.1f}" for t, a in data.items()))
    print()
    print("| m (trials = 2m) | A/A draws | A/A false alarms | rate (95 % Wilson) | "
          + " | ".join(f"power, {100 * float(d):.0f}-pt drop on {t} (any test / success test)"
                       for d in args.drops.split(",") for t in data) + " |")
    print("|" + "---|" * (4 + len(args.drops.split(",")) * len(data)))
    for m in (int(x) for x in args.sizes.split(",")):
        picks = subsets(n, m, args.draws, rng)
        alarms = 0
        power: dict[tuple[float, str], list[int]] = {}
        for pick in picks:
            rest = [i for i in range(n) if i not in pick]
            run = {t: a[list(pick)] for t, a in data.items()}
            base = {t: a[rest] for t, a in data.items()}
            alarms += gate(run, base, args.alpha)[0]
            for d in (float(x) for x in args.drops.split(",")):
                for t in data:
                    hit = dict(run)
                    hit[t] = thin(run[t], d / rates[t], rng)
                    any_fail, succ = gate(hit, base, args.alpha)
                    power.setdefault((d, t), [0, 0])
                    power[(d, t)][0] += any_fail
                    power[(d, t)][1] += succ[t]
        lo, hi = wilson_interval(alarms, len(picks))
        cells = [f"{100 * a / len(picks):.0f} % / {100 * s / len(picks):.0f} %" for a, s in power.values()]
        print(f"| {m} ({2 * m}) | {len(picks)} | {alarms} | {100 * alarms / len(picks):.1f} % "
              f"({100 * lo:.1f}–{100 * hi:.1f} %) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
