"""The judge: one attempt's outcome from what physics did (docs/evaluation.md).

Outcomes, checked in this order:

- ``collision``: the arm was blocked on its way to the grasp (tracking error held above the
  executor's threshold) with a robot-scene contact to show for it — it hit the table, the bin
  or the pile;
- ``ik_failure``: the grasp pose was not reached and nothing was hit: the differential IK did
  not bring the reference to a pose the reachability check accepted, or the arm lagged its
  reference without touching anything. Both are the harness's failures, not the detector's;
- ``success``: an object that was between the pads after closing ended inside the bin;
- ``missed``: the gripper closed on nothing;
- ``slipped``: something was held after closing but not after the lift;
- ``dropped``: held through the lift, but it fell before or outside the bin.

``unreachable``, ``no_grasp``, ``detector_error`` and ``sim_error`` are decided before or
around execution by the episode loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simbench.control.executor import ExecutionResult
from simbench.world.suite import BinConfig, WorkspaceConfig


@dataclass(frozen=True)
class Verdict:
    outcome: str
    target: int  # object index judged as grasped (-1 when none)
    n_lifted: int  # objects held after the lift (2+ = several picked at once)
    placed: tuple[int, ...]  # objects newly inside the bin


def in_bin(positions: np.ndarray, bin_cfg: BinConfig, table_height: float = 0.0) -> np.ndarray:
    """Whether object origins (N,3) lie inside the bin's walls, below its rim (+3 cm)."""
    c = np.asarray(bin_cfg.center)
    h = np.asarray(bin_cfg.inner_size) / 2
    inside = np.all(np.abs(positions[:, :2] - c) <= h, axis=1)
    low = positions[:, 2] < table_height + bin_cfg.wall_height + 0.03
    return inside & low


def out_of_workspace(positions: np.ndarray, workspace: WorkspaceConfig, margin: float = 0.05,
                     table_height: float = 0.0) -> np.ndarray:
    """Objects knocked out of play: beyond the workspace (+margin) or off the table."""
    outside = ~workspace.contains(positions[:, :2], margin=-margin)
    fallen = positions[:, 2] < table_height - 0.05
    return outside | fallen


def judge_attempt(result: ExecutionResult, was_in_bin: np.ndarray, now_in_bin: np.ndarray) -> Verdict:
    """Classify one executed attempt from the executor's observations and the bin state."""
    placed = tuple(int(i) for i in np.flatnonzero(now_in_bin & ~was_in_bin))
    n_lifted = len(result.in_hand_lifted)
    if not result.reached:
        blocked = result.failure == "blocked" and result.hit is not None
        return Verdict("collision" if blocked else "ik_failure", -1, 0, placed)
    grasped = result.in_hand_closed
    target = grasped[0] if grasped else -1
    if any(i in placed for i in grasped):
        target = next(i for i in grasped if i in placed)
        return Verdict("success", target, n_lifted, placed)
    if not grasped:
        return Verdict("missed", -1, 0, placed)
    if not result.in_hand_lifted:
        return Verdict("slipped", target, 0, placed)
    return Verdict("dropped", result.in_hand_lifted[0], n_lifted, placed)
