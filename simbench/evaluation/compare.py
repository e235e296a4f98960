"""``simbench compare RUN_A RUN_B``: paired differences between two runs of one suite.

Two runs pair when their suite name and suite configuration digest agree; their episodes
pair on the key (track, scene, trial, seed), so both detectors faced the same layouts and
noise. Per track, over the E paired episodes, with per-episode counts:

- success rate    = sum successes / sum attempts (NaN when a run has no attempts);
- completion rate = cleared episodes / E;
- declutter rate  = sum placed / sum n_objects.

Each difference B - A gets a paired-bootstrap percentile interval: draw E episode keys with
replacement (one draw for both runs, which keeps the pairing), recompute both pooled rates,
take the difference. Resampling whole episodes respects the correlation of attempts within
an episode, which the Wilson / Fisher intervals of :mod:`simbench.evaluation.metrics` ignore.
Completion is also tested with McNemar's exact test on the discordant episodes:
b = cleared by A only, c = cleared by B only, p = two-sided binomial(b; b + c, 1/2).
"""

from __future__ import annotations

import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from simbench.evaluation.gate import suite_digest
from simbench.evaluation.metrics import TRACK_ORDER
from simbench.evaluation.tables import read_episodes

__all__ = ["CompareError", "Diff", "PairedRuns", "TrackComparison", "Comparison", "pair_runs",
           "paired_bootstrap", "mcnemar_exact", "compare_runs", "render_comparison", "worse_reasons"]

KEY = ["track", "scene", "trial", "seed"]
COUNTS = ["n_objects", "attempts", "successes", "cleared", "placed", "pushed_in", "lost"]
METRICS = (("success", "successes", "attempts"), ("completion", "cleared", None),
           ("declutter", "placed", "n_objects"))  # (name, numerator, denominator; None = episodes)


class CompareError(ValueError):
    """The runs cannot be compared (not a run, or they do not pair)."""


@dataclass(frozen=True)
class PairedRuns:
    table: pd.DataFrame  # KEY, then <count>_a and <count>_b for each of COUNTS
    label_a: str
    label_b: str
    suite: str
    suite_digest: str | None
    dropped_a: int  # episodes only in A (left out)
    dropped_b: int  # episodes only in B


@dataclass(frozen=True)
class Diff:
    a: float
    b: float
    diff: float  # b - a
    lo: float
    hi: float
    gate_hi: float = math.nan  # one-sided upper bound at alpha / (4 x tracks), for --fail-if-worse


@dataclass(frozen=True)
class TrackComparison:
    track: str
    episodes: int
    rates: dict[str, Diff]  # success, completion, declutter
    b: int  # McNemar: cleared by A only
    c: int  # cleared by B only
    p: float


@dataclass(frozen=True)
class Comparison:
    paired: PairedRuns
    tracks: tuple[TrackComparison, ...]
    alpha: float  # intervals at level 1 - alpha, McNemar at alpha
    resamples: int
    seed: int

    @property
    def level(self) -> float:
        return 1 - self.alpha

    @property
    def test_alpha(self) -> float:
        """Per-test level of ``--fail-if-worse``: alpha over 4 tests (3 rates + McNemar) per
        track (Bonferroni), so an unchanged detector fails the gate with chance <= alpha."""
        return self.alpha / (4 * max(1, len(self.tracks)))


def _load(run_dir: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    if not (run_dir / "attempts.parquet").is_file() or not (run_dir / "episodes.parquet").is_file():
        raise CompareError(f"{run_dir} is not a run directory (no attempts.parquet / episodes.parquet)")
    try:
        manifest = json.loads((run_dir / "manifest.json").read_text())
    except (OSError, json.JSONDecodeError):
        raise CompareError(f"{run_dir} has no readable manifest.json (its suite cannot be checked)") from None
    eps = read_episodes(run_dir / "episodes.parquet")
    # Older writers lack these columns: placed defaults to successes as in EpisodeRecord; an
    # episode's seed derives from the run seed, so the run seed keys two old runs correctly.
    if "placed" not in eps:
        eps["placed"] = eps["successes"]
    if "pushed_in" not in eps:
        eps["pushed_in"] = 0
    if "seed" not in eps:
        eps["seed"] = int(manifest.get("seed", -1))
    if eps.duplicated(KEY).any():
        raise CompareError(f"{run_dir} has duplicate episode keys (track, scene, trial, seed)")
    return eps, manifest


def pair_runs(dir_a: Path, dir_b: Path) -> PairedRuns:
    """The episodes both runs played, one row per key; raises :class:`CompareError` if none."""
    (eps_a, man_a), (eps_b, man_b) = _load(Path(dir_a)), _load(Path(dir_b))
    suite_a, suite_b = man_a.get("suite", {}).get("name"), man_b.get("suite", {}).get("name")
    if suite_a != suite_b:
        raise CompareError(f"runs do not pair: suite {suite_a!r} vs {suite_b!r}")
    dig_a, dig_b = suite_digest(man_a), suite_digest(man_b)
    if dig_a != dig_b:
        raise CompareError(f"runs do not pair: suite {suite_a!r} configuration differs (digest {dig_a} vs {dig_b})")
    cols = KEY + COUNTS
    table = eps_a[cols].merge(eps_b[cols], on=KEY, how="inner", suffixes=("_a", "_b"))
    if table.empty:
        raise CompareError(f"runs do not pair: no common episode keys (track, scene, trial, seed) "
                           f"among A's {len(eps_a)} and B's {len(eps_b)} episodes")
    label = lambda d, m: f"{Path(d).name} ({m.get('detector', '?')})"
    return PairedRuns(table, label(dir_a, man_a), label(dir_b, man_b), str(suite_a), dig_a,
                      len(eps_a) - len(table), len(eps_b) - len(table))


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    # NaN, never 0, where the denominator is 0: a rate over nothing is unknown.
    return np.where(den > 0, num / np.where(den > 0, den, 1), np.nan)


def _rate(num: np.ndarray, den: np.ndarray) -> float:
    return float(_ratio(np.asarray(num.sum()), np.asarray(den.sum())))


def _resampled_diffs(num_a: np.ndarray, den_a: np.ndarray, num_b: np.ndarray, den_b: np.ndarray,
                     idx: np.ndarray) -> np.ndarray:
    """sum(num_b[i])/sum(den_b[i]) - sum(num_a[i])/sum(den_a[i]) for each row i of ``idx``
    (R resamples x E episode indices); resamples where a denominator is 0 are dropped."""
    d = _ratio(num_b[idx].sum(1), den_b[idx].sum(1)) - _ratio(num_a[idx].sum(1), den_a[idx].sum(1))
    return d[~np.isnan(d)]


def paired_bootstrap(num_a: np.ndarray, den_a: np.ndarray, num_b: np.ndarray, den_b: np.ndarray,
                     idx: np.ndarray, level: float) -> tuple[float, float]:
    """Percentile interval at ``level`` of the resampled differences (:func:`_resampled_diffs`);
    NaN, NaN when no resample has both denominators."""
    d = _resampled_diffs(num_a, den_a, num_b, den_b, idx)
    if d.size == 0:
        return math.nan, math.nan
    lo, hi = np.quantile(d, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p: binomial test of b successes in b + c at 1/2 (1.0 if b + c = 0)."""
    return 1.0 if b + c == 0 else float(binomtest(b, b + c, 0.5).pvalue)


def compare_runs(dir_a: Path, dir_b: Path, alpha: float = 0.05, resamples: int = 2000,
                 seed: int = 0) -> Comparison:
    """Per track B - A with (1 - alpha) paired-bootstrap intervals, and McNemar on cleared."""
    if not 0.0 < alpha < 1.0:
        raise CompareError(f"alpha must be in (0, 1), got {alpha}")
    if resamples < 1:
        raise CompareError(f"resamples must be positive, got {resamples}")
    paired = pair_runs(dir_a, dir_b)
    tracks = sorted(dict.fromkeys(paired.table["track"]),
                    key=lambda t: (TRACK_ORDER.index(t), "") if t in TRACK_ORDER else (len(TRACK_ORDER), t))
    out = []
    for track in tracks:
        rows = paired.table[paired.table["track"] == track]
        n = len(rows)
        # Seeded per track by name: a track's interval does not depend on which other tracks ran.
        rng = np.random.default_rng([seed, zlib.crc32(str(track).encode())])
        idx = rng.integers(0, n, size=(resamples, n))
        rates = {}
        for name, num, den in METRICS:
            arr = {s: (rows[f"{num}_{s}"].to_numpy(dtype=float),
                       np.ones(n) if den is None else rows[f"{den}_{s}"].to_numpy(dtype=float)) for s in "ab"}
            ra, rb = (_rate(*arr[s]) for s in "ab")
            lo, hi = paired_bootstrap(*arr["a"], *arr["b"], idx, 1 - alpha)
            d = _resampled_diffs(*arr["a"], *arr["b"], idx)
            gate_hi = float(np.quantile(d, 1 - alpha / (4 * len(tracks)))) if d.size else math.nan
            rates[name] = Diff(ra, rb, rb - ra, lo, hi, gate_hi)
        ca, cb = rows["cleared_a"].to_numpy(bool), rows["cleared_b"].to_numpy(bool)
        b, c = int((ca & ~cb).sum()), int((cb & ~ca).sum())
        out.append(TrackComparison(str(track), n, rates, b, c, mcnemar_exact(b, c)))
    return Comparison(paired, tuple(out), alpha, resamples, seed)


def worse_reasons(comp: Comparison) -> list[str]:
    """Why B is significantly worse than A (empty when it is not): per track and rate, the
    one-sided upper bound of B - A at :attr:`Comparison.test_alpha` below 0, or McNemar
    p < test_alpha with fewer B-only than A-only clears."""
    alpha = comp.test_alpha
    reasons = []
    for t in comp.tracks:
        for name, d in t.rates.items():
            if d.gate_hi < 0:  # NaN compares False: a rate over nothing is no evidence
                reasons.append(f"{t.track}: {name} rate B - A {d.diff:+.3f}, one-sided upper bound "
                               f"{d.gate_hi:+.3f} < 0 at alpha {alpha:.3g}")
        if t.p < alpha and t.c < t.b:
            reasons.append(f"{t.track}: cleared by A only {t.b}, by B only {t.c} (McNemar p {t.p:.3g} < {alpha:g})")
    return reasons


def _pct(level: float) -> str:
    return f"{100 * level:g}%"  # 97.5% stays 97.5%, not a rounded 98%


def _fmt(x: float, sign: bool = False) -> str:
    return "n/a" if math.isnan(x) else (f"{x:+.3f}" if sign else f"{x:.3f}")


def render_comparison(comp: Comparison) -> str:
    """Markdown: per track and rate, A, B, B - A and its interval; McNemar on the completion row."""
    p = comp.paired
    lines = [f"A: {p.label_a}", f"B: {p.label_b}",
             f"suite {p.suite} (config {p.suite_digest}); {len(p.table)} paired episodes; "
             f"{comp.resamples} paired-bootstrap resamples, seed {comp.seed}, {_pct(comp.level)} percentile intervals",
             "", f"| track | episodes | rate | A | B | B - A | {_pct(comp.level)} interval | McNemar b / c | p |",
             "|---|---:|---|---:|---:|---:|---|---:|---:|"]
    for t in comp.tracks:
        for name, d in t.rates.items():
            mc = f"| {t.b} / {t.c} | {t.p:.3g} |" if name == "completion" else "| | |"
            lines.append(f"| {t.track} | {t.episodes} | {name} | {_fmt(d.a)} | {_fmt(d.b)} | {_fmt(d.diff, True)} "
                         f"| [{_fmt(d.lo, True)}, {_fmt(d.hi, True)}] {mc}")
    if p.dropped_a or p.dropped_b:
        lines += ["", f"note: left out {p.dropped_a} episode(s) only in A and {p.dropped_b} only in B"]
    return "\n".join(lines)
