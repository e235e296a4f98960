"""Where attempts went: outcome counts per track, success by material, what collisions hit.

Three tidy frames behind the report's breakdown sections:

- :func:`outcome_table`: per track, the number of attempt rows of every outcome (counted or
  not), the objects ``lost`` and ``pushed_in`` (from the episodes), and the harness-failure
  share = (``ik_failure`` + ``sim_error`` rows) / executed rows;
- :func:`material_table`: per track and target material (the material of the object the
  executed grasp aimed at), counted attempts, successes, the success rate with its Wilson
  interval, and the outcome counts — only where a track's attempts aim at more than one
  material;
- :func:`hit_table`: per track, ``collision`` attempts by the robot part that touched first
  and the thing it touched.
"""

from __future__ import annotations

import math

import pandas as pd

from simbench.api.records import HARNESS_OUTCOMES, OUTCOMES
from simbench.evaluation.metrics import TRACK_ORDER, counted_attempts, wilson_interval

__all__ = ["outcome_table", "material_table", "hit_table", "EXECUTED_OUTCOMES"]

EXECUTED_OUTCOMES: tuple[str, ...] = tuple(
    o for o in OUTCOMES if o not in ("no_grasp", "detector_error", "unreachable"))
"""Outcomes of attempts in which the robot moved (the harness-failure share's denominator)."""


def _tracks(frame: pd.DataFrame) -> list[str]:
    present = list(dict.fromkeys(frame["track"])) if len(frame) else []
    return sorted(present, key=lambda t: (TRACK_ORDER.index(t), "") if t in TRACK_ORDER
                  else (len(TRACK_ORDER), t))


def _counts(att: pd.DataFrame) -> dict[str, int]:
    c = att["outcome"].value_counts()
    return {o: int(c.get(o, 0)) for o in OUTCOMES}


def outcome_table(attempts: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per track: every outcome's count, objects lost / pushed in, harness share."""
    rows = []
    for track in _tracks(episodes):
        att = attempts[attempts["track"] == track]
        eps = episodes[episodes["track"] == track]
        counts = _counts(att)
        executed = sum(counts[o] for o in EXECUTED_OUTCOMES)
        harness = sum(counts[o] for o in HARNESS_OUTCOMES)
        rows.append({"track": track, **counts, "lost": int(eps["lost"].sum()),
                     "pushed_in": int(eps["pushed_in"].sum()) if "pushed_in" in eps else 0,
                     "harness_share": harness / executed if executed else math.nan})
    return pd.DataFrame(rows, columns=["track", *OUTCOMES, "lost", "pushed_in", "harness_share"])


def material_table(attempts: pd.DataFrame) -> pd.DataFrame:
    """Success and outcomes per (track, target material), for tracks that mix materials."""
    cols = ["track", "material", "attempts", "successes", "success_rate", "ci_low", "ci_high", *OUTCOMES]
    if "material" not in attempts.columns:
        return pd.DataFrame(columns=cols)
    rows = []
    for track in _tracks(attempts):
        att = attempts[(attempts["track"] == track) & (attempts["material"] != "")]
        kinds = sorted(att["material"].unique())
        if len(kinds) < 2:
            continue
        for kind in kinds:
            mine = att[att["material"] == kind]
            counted = counted_attempts(mine)
            k, n = int(counted["success"].sum()), len(counted)
            lo, hi = wilson_interval(k, n)
            rows.append({"track": track, "material": kind, "attempts": n, "successes": k,
                         "success_rate": k / n if n else math.nan, "ci_low": lo, "ci_high": hi,
                         **_counts(mine)})
    return pd.DataFrame(rows, columns=cols)


def hit_table(attempts: pd.DataFrame) -> pd.DataFrame:
    """Collision attempts per (track, hit_part, hit_thing), most frequent first."""
    cols = ["track", "hit_part", "hit_thing", "collisions"]
    if "hit_part" not in attempts.columns:
        return pd.DataFrame(columns=cols)
    hits = attempts[attempts["outcome"] == "collision"]
    out = []
    for track in _tracks(hits):
        mine = hits[hits["track"] == track]
        grouped = mine.groupby(["hit_part", "hit_thing"]).size().reset_index(name="collisions")
        grouped = grouped.sort_values(["collisions", "hit_part", "hit_thing"], ascending=[False, True, True])
        out.append(grouped.assign(track=track))
    if not out:
        return pd.DataFrame(columns=cols)
    return pd.concat(out, ignore_index=True)[cols]
