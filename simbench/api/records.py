"""Result records: one :class:`AttemptRecord` per grasp attempt, one :class:`EpisodeRecord`
per clear-the-table episode, their outcomes and end reasons, and their table schema.

Column order and dtypes are fixed by :data:`ATTEMPT_SCHEMA` and :data:`EPISODE_SCHEMA`
(:mod:`simbench.evaluation.tables` builds and reads the pandas / parquet form). Timing
columns end in ``_s``; every other column is a pure function of the configuration and seeds.
Outcomes and end reasons are :class:`Outcome` / :class:`EndReason` (``StrEnum``: each member
is its string, so the tables hold plain strings).

Which rows count as attempts (the denominator of the success rate): every outcome except
``no_grasp`` (the robot did not move, the episode ends) and ``sim_error`` (the simulator,
not the detector, failed); see :data:`COUNTED_OUTCOMES`. ``EpisodeRecord.attempts`` must
follow the same rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import StrEnum

__all__ = [
    "EndReason",
    "Outcome",
    "OUTCOMES",
    "OUTCOME_COLOURS",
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
]


class Outcome(StrEnum):
    """How one attempt ended (:data:`OUTCOMES` documents each)."""

    SUCCESS = "success"
    MISSED = "missed"
    SLIPPED = "slipped"
    DROPPED = "dropped"
    UNREACHABLE = "unreachable"
    COLLISION = "collision"
    IK_FAILURE = "ik_failure"
    NO_GRASP = "no_grasp"
    DETECTOR_ERROR = "detector_error"
    SIM_ERROR = "sim_error"


class EndReason(StrEnum):
    """Why one episode ended (:data:`END_REASONS` documents each)."""

    CLEARED = "cleared"
    EMPTIED = "emptied"
    MAX_ATTEMPTS = "max_attempts"
    NO_GRASP = "no_grasp"
    CONSECUTIVE_FAILURES = "consecutive_failures"
    SIM_ERROR = "sim_error"


OUTCOMES: tuple[str, ...] = tuple(o.value for o in Outcome)
"""Attempt outcomes: success = the grasped object ended in the bin; missed = gripper closed
on nothing; slipped = lost during the lift; dropped = lost in transit to the bin; unreachable
= no valid grasp had an IK solution; collision = the arm or hand was measured to be blocked
(``hit_part`` / ``hit_thing`` say what touched what first); ik_failure = the differential IK
could not bring the reference to a pose the reachability check had accepted (a harness
failure, not the detector's); no_grasp = the detector returned no grasps; detector_error = it
raised or returned invalid grasps; sim_error = the simulation failed (unstable physics)."""

HARNESS_OUTCOMES: frozenset[str] = frozenset({"ik_failure", "sim_error"})
"""Outcomes that are failures of the harness (controller, physics), not of the detector."""

OUTCOME_COLOURS: dict[str, str] = {
    "success": "#2ca02c", "missed": "#bcbd22", "slipped": "#ff7f0e", "dropped": "#e377c2",
    "unreachable": "#7f7f7f", "collision": "#d62728", "ik_failure": "#8c564b", "no_grasp": "#c7c7c7",
    "detector_error": "#9467bd", "sim_error": "#17becf",
}
"""One display colour per outcome (RGB hex), the same in report figures and attempt thumbnails."""

END_REASONS: tuple[str, ...] = tuple(r.value for r in EndReason)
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
    otherwise). The executed grasp's geometry, NaN when none was executed: ``tilt_deg`` the
    approach's angle from straight down, ``grasp_depth`` the detector's depth along it (m),
    ``aim_dist_mm`` the pad centre's distance to the target's bounding boxes (0 inside),
    ``below_top_mm`` how far the pad centre was below the target's top, and ``closed_width``
    the pad separation where closing stopped (m; about 0 for a miss)."""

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
    tilt_deg: float = math.nan
    grasp_depth: float = math.nan
    aim_dist_mm: float = math.nan
    below_top_mm: float = math.nan
    closed_width: float = math.nan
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


