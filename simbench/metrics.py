"""Benchmark metrics: rates, Wilson intervals, the Table-4 aggregation, the regression test.

Definitions (DESIGN §4), over a set of episodes and their attempts:

- success rate    = successes / attempts, attempts counted by
  :data:`simbench.records.COUNTED_OUTCOMES` (no_grasp and sim_error rows excluded);
- completion rate = cleared episodes / episodes;
- declutter rate  = objects placed in the bin / objects presented (sum of ``n_objects``).

Totals pool counts (sum of successes / sum of attempts), as Table 4 of seed 000 does. The
95 % interval is Wilson's score interval on the pooled counts; it treats attempts as
independent, which ignores correlation within an episode (it is somewhat too narrow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd
from scipy.stats import fisher_exact

from simbench.records import COUNTED_OUTCOMES, OUTCOMES

__all__ = [
    "TRACK_ORDER",
    "TOTAL",
    "TABLE_COLUMNS",
    "wilson_interval",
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
"""Tracks in the seed's order; other tracks follow alphabetically."""
TOTAL = "Total"
TABLE_COLUMNS: tuple[str, ...] = (
    "track", "scene", "episodes", "objects", "attempts", "successes", "success_rate",
    "ci_low", "ci_high", "cleared", "completion_rate", "placed", "lost", "declutter_rate",
)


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
    """Objects in the bin per episode; files without ``placed`` fall back to ``successes``."""
    return episodes["placed"] if "placed" in episodes.columns else episodes["successes"]


def declutter_rate(episodes: pd.DataFrame) -> float:
    """Objects placed in the bin / objects presented, over all episodes (NaN if none)."""
    return _ratio(int(_placed(episodes).sum()), int(episodes["n_objects"].sum()))


def _track_key(track: str) -> tuple[int, str]:
    return (TRACK_ORDER.index(track), "") if track in TRACK_ORDER else (len(TRACK_ORDER), track)


def _row(track: str, scene: str, objects: int, eps: pd.DataFrame, att: pd.DataFrame) -> dict:
    rows = counted_attempts(att)
    k, n = int(rows["success"].sum()), len(rows)
    lo, hi = wilson_interval(k, n)
    placed = int(_placed(eps).sum())
    return {
        "track": track, "scene": scene, "episodes": len(eps), "objects": objects,
        "attempts": n, "successes": k, "success_rate": _ratio(k, n), "ci_low": lo, "ci_high": hi,
        "cleared": int(eps["cleared"].sum()), "completion_rate": completion_rate(eps),
        "placed": placed, "lost": int(eps["lost"].sum()),
        "declutter_rate": _ratio(placed, int(eps["n_objects"].sum())),
    }


def scene_table(attempts: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """Table 4 as a tidy frame: one row per (track, scene) and a ``Total`` row per track.

    Columns :data:`TABLE_COLUMNS`; ``scene`` is a string label (the scene index as stored, or
    ``"Total"``). ``objects`` is the scene's object count (its largest ``n_objects`` over
    trials); in the Total row it is the sum over scenes, as in the seed's Table 4. Rates are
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
