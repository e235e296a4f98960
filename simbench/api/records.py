"""Result records: one :class:`AttemptRecord` per grasp attempt, one :class:`EpisodeRecord`
per clear-the-table episode, and their DataFrame / parquet form.

Column order and dtypes are fixed by :data:`ATTEMPT_SCHEMA` and :data:`EPISODE_SCHEMA`;
:func:`attempts_frame`, :func:`episodes_frame` and the ``read_*`` functions always return
that order and those dtypes (extra columns of a newer writer are kept at the end). Timing
columns end in ``_s``; every other column is a pure function of the configuration and seeds.

Which rows count as attempts (the denominator of the success rate): every outcome except
``no_grasp`` (the robot did not move, the episode ends) and ``sim_error`` (the simulator,
not the detector, failed); see :data:`COUNTED_OUTCOMES`. ``EpisodeRecord.attempts`` must
follow the same rule.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any, Union

import pandas as pd

__all__ = [
    "OUTCOMES",
    "HARNESS_OUTCOMES",
    "END_REASONS",
    "ROBOT_PARTS",
    "HIT_THINGS",
    "COUNTED_OUTCOMES",
    "AttemptRecord",
    "EpisodeRecord",
    "ATTEMPT_SCHEMA",
    "EPISODE_SCHEMA",
    "ATTEMPT_REQUIRED",
    "EPISODE_REQUIRED",
    "is_counted",
    "attempts_frame",
    "episodes_frame",
    "write_parquet",
    "read_attempts",
    "read_episodes",
]

PathLike = Union[str, "os.PathLike[str]"]

OUTCOMES: tuple[str, ...] = (
    "success", "missed", "slipped", "dropped", "unreachable", "collision", "ik_failure",
    "no_grasp", "detector_error", "sim_error",
)
"""Attempt outcomes: success = the grasped object ended in the bin; missed = gripper closed
on nothing; slipped = lost during the lift; dropped = lost in transit to the bin; unreachable
= no valid grasp had an IK solution; collision = the arm or hand was measured to be blocked
(``hit_part`` / ``hit_thing`` say what touched what first); ik_failure = the differential IK
could not bring the reference to a pose the reachability check had accepted (a harness
failure, not the detector's); no_grasp = the detector returned no grasps; detector_error = it
raised or returned invalid grasps; sim_error = the simulation failed (unstable physics)."""

HARNESS_OUTCOMES: frozenset[str] = frozenset({"ik_failure", "sim_error"})
"""Outcomes that are failures of the harness (controller, physics), not of the detector."""

END_REASONS: tuple[str, ...] = (
    "cleared", "emptied", "max_attempts", "no_grasp", "consecutive_failures", "sim_error",
)
"""Why an episode ended: cleared = every object was placed in the bin by a grasp; emptied = no
object is left in play but some were lost or pushed into the bin without a grasp; the others
end with objects still on the table."""

ROBOT_PARTS: tuple[str, ...] = ("fingertip", "pad", "finger", "gripper", "camera", "arm")
"""``hit_part`` values: the robot part of the first contact in a blocked motion."""
HIT_THINGS: tuple[str, ...] = ("table", "bin", "target", "object", "floor")
"""``hit_thing`` values: what that part touched (``target`` = the object the grasp aimed at)."""

COUNTED_OUTCOMES: frozenset[str] = frozenset(OUTCOMES) - {"no_grasp", "sim_error"}


def is_counted(outcome: str) -> bool:
    """True when an attempt with this outcome counts in attempts / success-rate denominators."""
    return outcome in COUNTED_OUTCOMES


@dataclass(frozen=True)
class AttemptRecord:
    """One grasp attempt. ``score``/``width`` are NaN when no grasp was executed; ``object``
    is the object the judge found grasped (or ``""``); ``target`` is the object the executed
    grasp aimed at (nearest to the grasp point) and ``material`` its material kind (both
    ``""`` when nothing was executed); ``n_objects_lifted`` counts the objects carried into
    the bin (2 when a grasp took two at once); ``hit_part`` / ``hit_thing`` are the first
    contact of a ``collision`` (see :data:`ROBOT_PARTS`, :data:`HIT_THINGS`; ``""``
    otherwise)."""

    track: str
    scene: int
    trial: int
    attempt: int
    detector: str
    object: str
    outcome: str
    success: bool
    score: float = math.nan
    width: float = math.nan
    n_grasps: int = 0
    n_objects_lifted: int = 0
    target: str = ""
    material: str = ""
    hit_part: str = ""
    hit_thing: str = ""
    detect_s: float = 0.0
    exec_s: float = 0.0
    physics_s: float = 0.0
    render_s: float = 0.0
    ik_s: float = 0.0

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome {self.outcome!r} not one of {', '.join(OUTCOMES)}")
        if bool(self.success) != (self.outcome == "success"):
            raise ValueError(f"success={self.success} contradicts outcome {self.outcome!r}")
        if self.hit_part and self.hit_part not in ROBOT_PARTS:
            raise ValueError(f"hit_part {self.hit_part!r} not one of {', '.join(ROBOT_PARTS)}")
        if self.hit_thing and self.hit_thing not in HIT_THINGS:
            raise ValueError(f"hit_thing {self.hit_thing!r} not one of {', '.join(HIT_THINGS)}")


@dataclass(frozen=True)
class EpisodeRecord:
    """One clear-the-table episode (a trial of a scene). ``attempts``/``successes`` follow
    :data:`COUNTED_OUTCOMES`. Every object ends in one of four states: ``placed`` in the bin
    by a grasp of this episode (>= successes when an attempt carried two), ``pushed_in`` (it
    reached the bin without being grasped), ``lost`` (knocked or dropped out of play), or
    still on the table. ``cleared`` holds exactly when every object was placed
    (``placed == n_objects``) and the physics did not diverge; pushed-in and lost objects
    never count toward it."""

    track: str
    scene: int
    trial: int
    seed: int
    n_objects: int
    attempts: int
    successes: int
    cleared: bool
    lost: int
    end_reason: str
    wall_s: float = 0.0
    placed: int = -1
    pushed_in: int = 0

    def __post_init__(self) -> None:
        if self.end_reason not in END_REASONS:
            raise ValueError(f"end_reason {self.end_reason!r} not one of {', '.join(END_REASONS)}")
        if not 0 <= self.successes <= self.attempts:
            raise ValueError(f"successes {self.successes} not in [0, attempts={self.attempts}]")
        if self.placed < 0:  # default: one object per successful attempt
            object.__setattr__(self, "placed", self.successes)
        if self.placed + self.pushed_in + self.lost > self.n_objects:
            raise ValueError(f"placed {self.placed} + pushed_in {self.pushed_in} + lost {self.lost} "
                             f"exceed n_objects {self.n_objects}")
        # A diverged episode is never cleared, whatever its bookkeeping says.
        if bool(self.cleared) != (self.placed == self.n_objects and self.end_reason != "sim_error"):
            raise ValueError(f"cleared={self.cleared} contradicts placed {self.placed} of {self.n_objects} "
                             f"(end {self.end_reason})")


def _schema(cls: type) -> dict[str, str]:
    # Field annotations are strings here (``from __future__ import annotations``).
    kinds = {"str": "object", "int": "int64", "float": "float64", "bool": "bool"}
    return {f.name: kinds[str(f.type)] for f in fields(cls)}


ATTEMPT_SCHEMA: dict[str, str] = _schema(AttemptRecord)
EPISODE_SCHEMA: dict[str, str] = _schema(EpisodeRecord)
ATTEMPT_REQUIRED: tuple[str, ...] = (
    "track", "scene", "trial", "attempt", "detector", "object", "outcome", "success",
    "score", "width", "detect_s", "exec_s",
)
EPISODE_REQUIRED: tuple[str, ...] = (
    "track", "scene", "trial", "n_objects", "attempts", "successes", "cleared", "lost",
    "end_reason",
)


def _conform(df: pd.DataFrame, schema: Mapping[str, str], required: Iterable[str],
             what: str) -> pd.DataFrame:
    """Known columns first in schema order with schema dtypes, extra columns after."""
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise ValueError(f"{what} table lacks columns: {', '.join(missing)}")
    known = [c for c in schema if c in df.columns]
    extra = [c for c in df.columns if c not in schema]
    out = df.loc[:, known + extra].copy()
    for c in known:  # strings stay plain Python str in an object column on any pandas
        dtype = schema[c]
        out[c] = out[c].astype(str).astype(object) if dtype == "object" else out[c].astype(dtype)
    return out.reset_index(drop=True)


def _frame(records: Iterable[Any], schema: Mapping[str, str], required: Iterable[str],
           what: str) -> pd.DataFrame:
    rows = [asdict(r) for r in records]
    df = pd.DataFrame(rows, columns=list(schema)) if rows else pd.DataFrame(
        {c: pd.Series(dtype=t) for c, t in schema.items()})
    return _conform(df, schema, required, what)


def attempts_frame(records: Iterable[AttemptRecord]) -> pd.DataFrame:
    """DataFrame of attempt records, columns/dtypes as :data:`ATTEMPT_SCHEMA` (empty ok)."""
    return _frame(records, ATTEMPT_SCHEMA, ATTEMPT_REQUIRED, "attempts")


def episodes_frame(records: Iterable[EpisodeRecord]) -> pd.DataFrame:
    """DataFrame of episode records, columns/dtypes as :data:`EPISODE_SCHEMA` (empty ok)."""
    return _frame(records, EPISODE_SCHEMA, EPISODE_REQUIRED, "episodes")


def write_parquet(df: pd.DataFrame, path: PathLike) -> None:
    """Write a records DataFrame to parquet (pyarrow, no index)."""
    df.to_parquet(path, engine="pyarrow", index=False)


def read_attempts(path: PathLike) -> pd.DataFrame:
    """Read ``attempts.parquet``; checks the required columns and restores order/dtypes."""
    return _conform(pd.read_parquet(path, engine="pyarrow"), ATTEMPT_SCHEMA, ATTEMPT_REQUIRED,
                    "attempts")


def read_episodes(path: PathLike) -> pd.DataFrame:
    """Read ``episodes.parquet``; checks the required columns and restores order/dtypes."""
    return _conform(pd.read_parquet(path, engine="pyarrow"), EPISODE_SCHEMA, EPISODE_REQUIRED,
                    "episodes")
