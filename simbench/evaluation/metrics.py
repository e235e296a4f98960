"""Benchmark metrics: rates, their intervals, the Table-4 aggregation, the regression test.

Definitions, over a set of episodes and their attempts:

- success rate    = successes / attempts, attempts counted by
  :data:`simbench.api.records.COUNTED_OUTCOMES` (no_grasp and sim_error rows excluded);
- completion rate = cleared episodes / episodes, an episode being cleared only when every
  object was placed in the bin by one of its grasps (pushed-in and lost objects never count);
- declutter rate  = objects placed in the bin by a grasp / objects presented.

Totals pool counts (sum of successes / sum of attempts), as Table 4 of the GA-Grasp paper
does. Intervals (95 %):

- success: Wilson's score interval on the pooled counts, which treats attempts as
  independent, and beside it an episode-level (cluster) bootstrap: episodes resampled with
  replacement, the pooled rate recomputed, percentiles taken. Attempts of one episode share a
  scene and a detector's habits, so Wilson's interval is too narrow; the cluster interval is
  the honest one. It is seeded (reports are reproducible) and left out below
  :data:`MIN_CLUSTER_EPISODES` episodes, where a percentile bootstrap means little;
- completion: Wilson's interval over episodes (episodes are independent).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.stats import fisher_exact

from simbench.api.records import COUNTED_OUTCOMES, OUTCOMES

__all__ = [
    "TRACK_ORDER",
    "TOTAL",
    "TABLE_COLUMNS",
    "wilson_interval",
    "cluster_bootstrap_interval",
    "success_rate",
    "completion_rate",
    "declutter_rate",
    "counted_attempts",
    "scene_table",
    "track_totals",
    "outcome_counts",
    "one_sided_drop_test",
    "GateResult",
    "drop_gate",
]

TRACK_ORDER: tuple[str, ...] = ("transparent", "general")
"""Tracks in GA-Grasp Table 4's order; other tracks follow alphabetically."""
TOTAL = "Total"
TABLE_COLUMNS: tuple[str, ...] = (
    "track", "scene", "episodes", "objects", "attempts", "successes", "success_rate",
    "ci_low", "ci_high", "episode_ci_low", "episode_ci_high", "cleared", "completion_rate",
    "completion_ci_low", "completion_ci_high", "placed", "pushed_in", "lost", "declutter_rate",
)
MIN_CLUSTER_EPISODES = 5  # fewer episodes: no cluster interval (a dash)
BOOTSTRAP_RESAMPLES = 2000


def _ratio(k: float, n: float) -> float:
    return float(k) / float(n) if n > 0 else math.nan


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``k / n`` (NaNs when ``n == 0``).

    With ``p = k/n``: centre ``(p + z²/2n) / (1 + z²/n)``, half-width
    ``z·sqrt(p(1−p)/n + z²/4n²) / (1 + z²/n)``. Exact 0 / 1 bounds at ``k = 0`` / ``k = n``.
    """
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    p, z2 = k / n, z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


def cluster_bootstrap_interval(k: np.ndarray, n: np.ndarray, seed: int | str = 0,
                               resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95,
                               min_clusters: int = MIN_CLUSTER_EPISODES) -> tuple[float, float]:
    """Percentile interval of ``sum k / sum n`` with clusters (episodes) resampled.

    ``k``, ``n``: successes and attempts per episode. Each of ``resamples`` draws picks E
    episodes with replacement and pools them; draws with no attempts are dropped. ``seed``
    (an int, or a label hashed with CRC-32) fixes the draws, so the interval is reproducible.
    NaNs with fewer than ``min_clusters`` episodes or no attempts at all.
    """
    k, n = np.asarray(k, dtype=float), np.asarray(n, dtype=float)
    if len(k) < max(min_clusters, 1) or n.sum() <= 0:
        return (math.nan, math.nan)
    s = zlib.crc32(seed.encode()) if isinstance(seed, str) else int(seed)
    idx = np.random.default_rng(s).integers(0, len(k), size=(resamples, len(k)))
    kk, nn = k[idx].sum(axis=1), n[idx].sum(axis=1)
    rates = kk[nn > 0] / nn[nn > 0]
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(rates, [tail, 100.0 - tail])
    return (float(lo), float(hi))


def counted_attempts(attempts: pd.DataFrame) -> pd.DataFrame:
    """The attempt rows that count (outcome in ``COUNTED_OUTCOMES``)."""
    return attempts[attempts["outcome"].isin(COUNTED_OUTCOMES)]


def success_rate(attempts: pd.DataFrame) -> float:
    """Successes / counted attempts (NaN without attempts)."""
    rows = counted_attempts(attempts)
    return _ratio(int(rows["success"].sum()), len(rows))


def completion_rate(episodes: pd.DataFrame) -> float:
    """Cleared episodes / episodes (NaN without episodes)."""
    return _ratio(int(episodes["cleared"].sum()), len(episodes))


def _placed(episodes: pd.DataFrame) -> pd.Series:
    """Objects placed by a grasp per episode; files without ``placed`` fall back to ``successes``."""
    return episodes["placed"] if "placed" in episodes.columns else episodes["successes"]


def _pushed_in(episodes: pd.DataFrame) -> int:
    return int(episodes["pushed_in"].sum()) if "pushed_in" in episodes.columns else 0


def declutter_rate(episodes: pd.DataFrame) -> float:
    """Objects placed in the bin by a grasp / objects presented (NaN if none)."""
    return _ratio(int(_placed(episodes).sum()), int(episodes["n_objects"].sum()))


def _track_key(track: str) -> tuple[int, str]:
    return (TRACK_ORDER.index(track), "") if track in TRACK_ORDER else (len(TRACK_ORDER), track)


def _row(track: str, scene: str, objects: int, eps: pd.DataFrame, att: pd.DataFrame) -> dict:
    rows = counted_attempts(att)
    k, n = int(rows["success"].sum()), len(rows)
    lo, hi = wilson_interval(k, n)
    # The cluster interval resamples episodes: their own counts follow the attempt rule.
    elo, ehi = cluster_bootstrap_interval(eps["successes"].to_numpy(), eps["attempts"].to_numpy(),
                                          seed=f"{track}/{scene}")
    cleared = int(eps["cleared"].sum())
    clo, chi = wilson_interval(cleared, len(eps))
    placed = int(_placed(eps).sum())
    return {
        "track": track, "scene": scene, "episodes": len(eps), "objects": objects,
        "attempts": n, "successes": k, "success_rate": _ratio(k, n), "ci_low": lo, "ci_high": hi,
        "episode_ci_low": elo, "episode_ci_high": ehi,
        "cleared": cleared, "completion_rate": completion_rate(eps),
        "completion_ci_low": clo, "completion_ci_high": chi,
        "placed": placed, "pushed_in": _pushed_in(eps), "lost": int(eps["lost"].sum()),
        "declutter_rate": _ratio(placed, int(eps["n_objects"].sum())),
    }


def scene_table(attempts: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """Table 4 as a tidy frame: one row per (track, scene) and a ``Total`` row per track.

    Columns :data:`TABLE_COLUMNS`; ``scene`` is a string label (the scene index as stored, or
    ``"Total"``). ``objects`` is the scene's object count (its largest ``n_objects`` over
    trials); in the Total row it is the sum over scenes, as in GA-Grasp's Table 4. Rates are
    fractions in [0, 1]. Scenes come from ``episodes``; attempts are matched on
    (track, scene).
    """
    out: list[dict] = []
    for track in sorted(episodes["track"].unique(), key=_track_key):
        eps_t = episodes[episodes["track"] == track]
        att_t = attempts[attempts["track"] == track]
        objects_total = 0
        for scene in sorted(eps_t["scene"].unique()):
            eps = eps_t[eps_t["scene"] == scene]
            objects = int(eps["n_objects"].max())
            objects_total += objects
            out.append(_row(track, str(scene), objects, eps, att_t[att_t["scene"] == scene]))
        out.append(_row(track, TOTAL, objects_total, eps_t, att_t))
    return pd.DataFrame(out, columns=list(TABLE_COLUMNS))


def track_totals(attempts: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """Only the Total rows of :func:`scene_table`, indexed by track."""
    table = scene_table(attempts, episodes)
    return table[table["scene"] == TOTAL].set_index("track")


def outcome_counts(attempts: pd.DataFrame) -> pd.DataFrame:
    """Attempt rows per outcome (all outcomes, counted or not), one row per track."""
    counts = attempts.groupby(["track", "outcome"]).size().unstack(fill_value=0)
    counts = counts.reindex(columns=list(OUTCOMES), fill_value=0)
    return counts.loc[sorted(counts.index, key=_track_key)]


def one_sided_drop_test(k_run: int, n_run: int, k_base: int, n_base: int) -> float:
    """p-value that the run's success rate is *lower* than the baseline's.

    One-sided Fisher exact test on the 2×2 table ``[[k_run, n_run − k_run], [k_base,
    n_base − k_base]]`` (alternative: odds ratio < 1), i.e. ``P(X <= k_run)`` for the
    hypergeometric law of the run's successes given both margins. Exact at any size and at
    rates near 0 or 1, where a z-test misbehaves; conservative, so the gate's false-alarm
    rate stays below ``alpha``. Returns 1.0 when either side has no attempts.
    """
    for k, n in ((k_run, n_run), (k_base, n_base)):
        if not 0 <= k <= n:
            raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n_run == 0 or n_base == 0:
        return 1.0
    table = [[k_run, n_run - k_run], [k_base, n_base - k_base]]
    return float(fisher_exact(table, alternative="less").pvalue)


@dataclass(frozen=True)
class GateResult:
    """Outcome of the regression gate: ``failed`` when the drop is significant at ``alpha``."""

    failed: bool
    p_value: float
    reason: str


def drop_gate(k_run: int, n_run: int, k_base: int, n_base: int, alpha: float = 0.05,
              label: str = "success rate") -> GateResult:
    """Apply :func:`one_sided_drop_test` at level ``alpha`` with a one-line reason."""
    p = one_sided_drop_test(k_run, n_run, k_base, n_base)
    r_run, r_base = _ratio(k_run, n_run), _ratio(k_base, n_base)
    verdict = "significantly below" if p < alpha else "not significantly below"
    reason = (f"{label} {r_run:.1%} ({k_run}/{n_run}) is {verdict} baseline {r_base:.1%} "
              f"({k_base}/{n_base}): one-sided Fisher p = {p:.3g}, alpha = {alpha:g}")
    return GateResult(failed=p < alpha, p_value=p, reason=reason)
