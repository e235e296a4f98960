"""Pick-and-place execution through physics: IK targets tracked by joint position actuators.

One call of :meth:`PickPlaceExecutor.execute` executes one grasp (step 4 of an episode,
docs/evaluation.md; the motion in docs/robot.md):

1. pre-shape the gripper to the grasp width (plus clearance), while
2. translating the TCP to the pre-grasp point keeping the initial orientation; rotate to the
   grasp orientation; advance along the approach axis to the grasp pose;
3. close until the fingers stall (the actuator keeps its force limit, as the 2F-85 does);
4. lift straight up, return to the initial pose, move over the bin, open, return.
   When nothing is between the pads after closing (or after the lift) the bin trip is skipped.

Control: every ``control_dt`` (50 Hz) the differential IK advances a joint *reference*
toward the interpolated Cartesian target (one mink QP per period, on a persistent
Configuration). The position actuators get the reference linearly interpolated over the
physics substeps plus a velocity feed-forward ``(kv/kp)·q̇_ref``: MuJoCo's position servo is
``τ = kp (ctrl − q) − kv q̇``, so ``ctrl = q_ref + (kv/kp) q̇_ref`` makes it the PD law
``kp (q_ref − q) + kv (q̇_ref − q̇)`` and removes the ``(kv/kp)·v`` ≈ 0.06 s · v lag (3 cm at
0.5 m/s) that would otherwise look like a collision. The executor only *observes* which
objects touch the fingers; nothing but physics moves objects.

Blocked arm: the measured TCP deviating from the reference TCP by more than ``blocked_error``
for ``blocked_time`` means something immovable is in the way (table, bin, a jammed pile, the
fingertips landing on an object). The reference then snaps to the measured joints (a
collision reflex, as the Franka controller's) and the arm retreats; the first robot-scene
contact of that motion (:mod:`simbench.control.contacts`) says what hit what. A reference
the differential IK cannot bring to the grasp pose, which the reachability check accepted,
is reported apart (``failure="unreached"``): a failure of the controller, not a collision.

Measured, 2 shared CPU cores (numbers in the commit log). Test scene of
tests/control/test_executor.py (primitive objects): one pick-and-place is 5.7–8.8 s simulated
(mean 7.0 s) and ~0.2 s wall: physics 73 %, IK 23 % (0.15 ms per mink step, ~300 steps
plus two ~1 ms reachability solves), other 4 %. Table-4 scenes (mesh objects, antipodal,
42 counted attempts, ``simbench bench attempt --track all``): 5.75 s simulated and 0.33 s
wall per attempt, of which physics 61 % (objects at rest sleep: 3.6 contacts per control
period), IK 31 %, other 8 %.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from simbench.api.grasps import pose_matrix
from simbench.control.contacts import ContactClassifier, Hit
from simbench.control.divergence import divergence, divergence_warnings
from simbench.control.gripper import CloseConfig, Gripper
from simbench.control.ik import (
    PANDA_MAX_JOINT_SPEED,
    SPEED_FRACTION,
    PandaIK,
    pose_error,
)
from simbench.control.motion import (
    MIN_JERK_PEAK,
    Segment,
    SpeedLimits,
    min_jerk,
    translate_then_rotate,
)
from simbench.control.timings import PhaseTiming, Timings
from simbench.world import robot


class SimulationError(RuntimeError):
    """Physics diverged (NaN state or a MuJoCo warning); the episode cannot go on."""


@dataclass(frozen=True)
class ExecutorConfig:
    control_dt: float = 0.02  # 50 Hz IK / actuator targets
    pregrasp_distance: float = 0.10  # m back along the approach axis
    lift_height: float = 0.20  # m straight up after closing
    width_clearance: float = 0.02  # pre-shape opening = grasp width + this (m): 1 cm a side
    speeds: SpeedLimits = field(default_factory=SpeedLimits)
    close: CloseConfig = field(default_factory=CloseConfig)  # close-until-stall (gripper.py)
    # A segment ends when the reference is within these of its end pose (and, for a "settle"
    # segment, the measured TCP within `settle_tolerance` of the reference), or after max_settle.
    reach_tolerance: float = 0.001
    reach_rotation: float = float(np.deg2rad(0.5))
    settle_tolerance: float = 0.002
    # ... and one whose reference times out still counts as reached within these (the IK's
    # reachability check, ``PandaIK.solve``, is stricter: 2 mm, 2 degrees).
    accept_error: float = 0.005
    accept_rotation: float = float(np.deg2rad(3.0))
    max_settle_time: float = 0.5
    # Blocked: 10 mm of TCP tracking error held for 0.1 s, or a settling segment that ends with
    # the TCP > 2 x settle_tolerance off its reference (the arm resting against something).
    # Free motion with the feed-forward tracks to within 6 mm (measured peak 5.7 mm, 0.8 m/s
    # with a held box; < 2 mm during the advance), so there are no false alarms; the
    # fingertips pressing on an object's top end the advance ~6 mm short (at ~80 N).
    blocked_error: float = 0.010
    blocked_time: float = 0.10
    retreat_distance: float = 0.08  # back along the approach axis after a blocked approach
    # Release: the held objects' lowest point ends `release_clearance` above the bin rim, over
    # the bin centre; objects then fall ~3 cm and stay in (measured: no bounce-outs).
    release_clearance: float = 0.03
    release_time: float = 0.30  # s waited after opening over the bin, for the object to land
    release_gap: float = 0.015  # m each pad backs off from the object to release it


@dataclass(frozen=True)
class ExecutionResult:
    """What happened, as observations for the judge."""

    reached: bool  # the grasp pose was reached without being blocked
    blocked_in: str  # approach segment where the arm stopped ("" if never)
    in_hand_closed: tuple[int, ...]  # objects touching both fingers after closing
    in_hand_lifted: tuple[int, ...]  # ... after the lift
    in_hand_at_bin: tuple[int, ...]  # ... over the bin, before opening
    final_opening: float  # pad separation when the close stalled (m)
    sim_time: float
    failure: str = ""  # why the grasp pose was not reached: "blocked" or "unreached" ("" if it was)
    hit: Hit | None = None  # first robot-scene contact of the blocked segment


class PickPlaceExecutor:
    """Runs grasps on one scene's physics model; reuse it across attempts and trials."""

    def __init__(self, model: mujoco.MjModel, geom_object: np.ndarray, bin_center: tuple[float, float],
                 bin_rim_height: float, table_height: float = 0.0,
                 config: ExecutorConfig | None = None, pad_friction: np.ndarray | None = None) -> None:
        """``pad_friction``: pad-object sliding friction per object index (None: the model's)."""
        self.model = model
        self.config = cfg = config or ExecutorConfig()
        self.ids = ids = robot.RobotIds.from_model(model)
        self.ik = PandaIK(table_height=table_height)
        self.geom_object = np.asarray(geom_object)
        self.bin_center = np.asarray(bin_center, dtype=float)
        self.bin_rim_height = float(bin_rim_height)
        self.table_height = float(table_height)
        self.n_substeps = max(1, round(cfg.control_dt / model.opt.timestep))
        self.home_tcp = self.ik.tcp_pose(robot.HOME_QPOS)
        acts = ids.arm_actuators
        self._ff = -model.actuator_biasprm[acts, 2] / model.actuator_gainprm[acts, 0]  # kv / kp
        self._ctrl_lo, self._ctrl_hi = model.actuator_ctrlrange[acts, 0], model.actuator_ctrlrange[acts, 1]
        self.gripper = Gripper(model, ids, self.geom_object)
        self.gripper.set_object_pad_friction(pad_friction)
        self.contacts = ContactClassifier(model, self.geom_object)
        self.last_hit: Hit | None = None  # first contact of the last follow() (None: none)
        self._joint_speed = PANDA_MAX_JOINT_SPEED * SPEED_FRACTION
        self.timings = Timings()
        self._q_ref = robot.HOME_QPOS.copy()
        self._warnings0 = 0  # divergence warnings counted before this attempt
        self._phase: PhaseTiming | None = None  # where _physics and IK time go (bench attempt)
        self.max_tracking_error = 0.0  # of the last follow() (m), for diagnostics

    # -- low level --------------------------------------------------------------------------
    def _arm_q(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.ids.arm_qpos_adr].copy()

    def _enter(self, name: str) -> None:
        """Book the physics and IK that follow under phase ``name``."""
        self._phase = self.timings.phases.setdefault(name, PhaseTiming())
        self._phase.count += 1

    def _ik_time(self, seconds: float) -> None:
        self.timings.ik_s += seconds
        if self._phase is not None:
            self._phase.ik_s += seconds

    def _check(self, data: mujoco.MjData) -> None:
        why = divergence(data, self._warnings0)
        if why:
            raise SimulationError(f"physics diverged: {why}")

    def _physics(self, data: mujoco.MjData, q_from: np.ndarray | None = None,
                 q_to: np.ndarray | None = None) -> None:
        """Advance one control period; with (q_from, q_to), ramp the arm reference between them."""
        t0 = time.perf_counter()
        if q_from is None or q_to is None:
            mujoco.mj_step(self.model, data, nstep=self.n_substeps)
        else:
            n, acts = self.n_substeps, self.ids.arm_actuators
            ff = self._ff * (q_to - q_from) / self.config.control_dt
            for k in range(1, n + 1):
                c = q_from + (k / n) * (q_to - q_from) + ff
                data.ctrl[acts] = np.clip(c, self._ctrl_lo, self._ctrl_hi)
                mujoco.mj_step(self.model, data)
        self.gripper.update_pad_friction(data)
        elapsed = time.perf_counter() - t0
        self.timings.physics_s += elapsed
        if self._phase is not None:
            ph = self._phase
            ph.periods += 1
            ph.sim_s += self.n_substeps * self.model.opt.timestep
            ph.physics_s += elapsed
            ph.contacts += data.ncon
        self._check(data)

    def _tcp(self, data: mujoco.MjData) -> np.ndarray:
        return pose_matrix(data.site_xmat[self.ids.tcp_site].reshape(3, 3), data.site_xpos[self.ids.tcp_site])

    def _hold_arm(self, data: mujoco.MjData) -> None:
        data.ctrl[self.ids.arm_actuators] = np.clip(self._q_ref, self._ctrl_lo, self._ctrl_hi)

    def _track(self, data: mujoco.MjData, q_new: np.ndarray, ref_tcp: np.ndarray) -> float:
        """Drive the arm one control period toward ``q_new``; TCP tracking error (m) after it."""
        self._physics(data, self._q_ref, q_new)
        self._q_ref = q_new
        err = float(np.linalg.norm(data.site_xpos[self.ids.tcp_site] - ref_tcp[:3, 3]))
        self.max_tracking_error = max(self.max_tracking_error, err)
        return err

    def _reflex(self, data: mujoco.MjData) -> str:
        """Blocked: the reference snaps to the measured joints (stop pushing)."""
        self._q_ref = self._arm_q(data)
        self._hold_arm(data)
        return "blocked"

    def follow(self, data: mujoco.MjData, segment: Segment, settle: bool = False) -> str:
        """Track one Cartesian segment: "" when done, "blocked" (collision), "unreached"."""
        cfg, dt = self.config, self.config.control_dt
        blocked_for, t, err = 0.0, 0.0, 0.0
        self.max_tracking_error = 0.0
        self.last_hit = None
        n_move = int(np.ceil(segment.duration / dt))
        for k in range(n_move + int(np.ceil(cfg.max_settle_time / dt))):
            t += dt
            t0 = time.perf_counter()
            q_new = self.ik.step(self._q_ref, segment.at(t), dt)
            ref_tcp = self.ik.current_tcp()
            self._ik_time(time.perf_counter() - t0)
            err = self._track(data, q_new, ref_tcp)
            if self.last_hit is None:
                self.last_hit = self.contacts.first_hit(data)
            blocked_for = blocked_for + dt if err > cfg.blocked_error else 0.0
            if blocked_for >= cfg.blocked_time:
                return self._reflex(data)
            if k + 1 >= n_move:
                dp, dr = pose_error(ref_tcp, segment.end)
                if dp < cfg.reach_tolerance and dr < cfg.reach_rotation and (
                        not settle or err < cfg.settle_tolerance):
                    self._hold_arm(data)
                    return ""
        # Timed out. The arm resting against something (pressing on an object or the table)
        # counts as blocked; a reference the IK could not bring to the target as unreached.
        self._hold_arm(data)
        if settle and err > 2 * cfg.settle_tolerance:
            return self._reflex(data)
        dp, dr = pose_error(self.ik.current_tcp(), segment.end)
        return "" if dp < cfg.accept_error and dr < cfg.accept_rotation else "unreached"

    def move_joints(self, data: mujoco.MjData, q_goal: np.ndarray, settle: bool = True) -> str:
        """Minimum-jerk joint-space move of the reference to ``q_goal``: "" or "blocked".

        Used for the returns to the observation pose: they end at exactly ``HOME_QPOS``, so
        every attempt starts from the same configuration (Cartesian returns left the elbow
        up to 0.3 rad off after a few attempts, and the next approach's IK path differed).
        """
        cfg, dt = self.config, self.config.control_dt
        q0 = self._q_ref.copy()
        dq = np.asarray(q_goal, dtype=float) - q0
        duration = max(MIN_JERK_PEAK * float(np.max(np.abs(dq) / self._joint_speed)), dt)
        n_move = int(np.ceil(duration / dt))
        blocked_for, err = 0.0, 0.0
        self.max_tracking_error = 0.0
        for k in range(n_move + int(np.ceil(cfg.max_settle_time / dt))):
            q_new = q0 + min_jerk((k + 1) * dt / duration) * dq
            t0 = time.perf_counter()
            ref_tcp = self.ik.tcp_pose(q_new)
            self._ik_time(time.perf_counter() - t0)
            err = self._track(data, q_new, ref_tcp)
            blocked_for = blocked_for + dt if err > cfg.blocked_error else 0.0
            if blocked_for >= cfg.blocked_time:
                return self._reflex(data)
            if k + 1 >= n_move and (not settle or err < cfg.settle_tolerance):
                break
        self._hold_arm(data)
        return ""

    def move_to(self, data: mujoco.MjData, target: np.ndarray, linear: float, name: str,
                settle: bool = False) -> str:
        """Straight line from the current reference TCP to ``target``."""
        start = self.ik.tcp_pose(self._q_ref)
        seg = Segment.between(start, target, linear, self.config.speeds.angular, name)
        return self.follow(data, seg, settle)

    def hold(self, data: mujoco.MjData, seconds: float) -> None:
        self._hold_arm(data)
        for _ in range(max(1, round(seconds / self.config.control_dt))):
            self._physics(data)

    # -- gripper ----------------------------------------------------------------------------
    def opening(self, data: mujoco.MjData) -> float:
        return self.gripper.opening(data)

    def set_opening(self, data: mujoco.MjData, opening: float) -> None:
        self.gripper.command(data, opening)

    def close_until_stall(self, data: mujoco.MjData) -> float:
        """Close until the pads stall (arm held still); the opening when closing stopped."""
        self._hold_arm(data)
        return self.gripper.close_until_stall(data, lambda: self._physics(data), self.config.control_dt,
                                              self.config.close)

    def objects_in_hand(self, data: mujoco.MjData) -> tuple[int, ...]:
        return self.gripper.objects_in_hand(data)

    def release_pose(self, data: mujoco.MjData, objects: tuple[int, ...]) -> np.ndarray:
        """TCP pose over the bin (home orientation) that puts the held objects just above the rim."""
        here = self._tcp(data)
        centre, low = self.gripper.held_extent(data, objects)
        hang = max(0.0, here[2, 3] - low)
        z = self.bin_rim_height + self.config.release_clearance + hang
        xy = self.bin_center - (centre - here[:2, 3])
        return pose_matrix(self.home_tcp[:3, :3], np.array([xy[0], xy[1], min(z, self.home_tcp[2, 3])]))

    # -- the pick-and-place sequence --------------------------------------------------------
    def execute(self, data: mujoco.MjData, grasp_tcp: np.ndarray, width: float) -> ExecutionResult:
        """Run the pick-and-place (docs/robot.md) for a TCP grasp pose (4×4, world) and opening."""
        cfg, sp = self.config, self.config.speeds
        t_start = data.time
        self._warnings0 = divergence_warnings(data)
        self.gripper.reset_pad_friction()
        mujoco.mj_forward(self.model, data)
        self._q_ref = self._arm_q(data)
        approach = grasp_tcp[:3, 2]
        pregrasp = pose_matrix(grasp_tcp[:3, :3], grasp_tcp[:3, 3] - cfg.pregrasp_distance * approach)
        self.set_opening(data, width + cfg.width_clearance)
        blocked_in, failure, hit = "", "", None
        # Redundancy hint for the approach: the reachability check's solution at the grasp.
        self._enter("plan")
        t0 = time.perf_counter()
        r_pre = self.ik.solve(pregrasp, robot.HOME_QPOS)
        r_grasp = self.ik.solve(grasp_tcp, r_pre.q)
        self._ik_time(time.perf_counter() - t0)
        self.ik.set_posture(r_grasp.q if r_grasp.converged else None)
        try:
            start = self.ik.tcp_pose(self._q_ref)
            for seg in translate_then_rotate(start, pregrasp, grasp_tcp, sp):
                self._enter(seg.name)
                failure = self.follow(data, seg, settle=seg.name == "advance")
                if failure:
                    blocked_in = seg.name
                    hit = self.last_hit if failure == "blocked" else None
                    break
        finally:
            self.ik.set_posture()
        reached = not blocked_in
        in_closed: tuple[int, ...] = ()
        in_lifted: tuple[int, ...] = ()
        in_bin: tuple[int, ...] = ()
        opening = self.opening(data)
        if reached:
            self._enter("close")
            opening = self.close_until_stall(data)
            in_closed = self.objects_in_hand(data)
            here = self.ik.tcp_pose(self._q_ref)
            lifted = pose_matrix(here[:3, :3], here[:3, 3] + np.array([0, 0, cfg.lift_height]))
            self._enter("lift")
            self.follow(data, Segment.between(here, lifted, sp.lift, sp.angular, "lift"))
            in_lifted = self.objects_in_hand(data) if in_closed else ()
            if in_lifted:
                self._enter("return")
                self.move_joints(data, robot.HOME_QPOS, settle=False)  # "return" to the initial pose
                held = self.objects_in_hand(data) or in_lifted
                self._enter("to_bin")
                self.move_to(data, self.release_pose(data, held), sp.linear, "to_bin", settle=True)
                in_bin = self.objects_in_hand(data)
                self._enter("release")
                # Open only a little: a finger inside a hollow object (a rim grasp) opened to
                # the full stroke wedges against the far wall and carries it away (seen).
                self.set_opening(data, opening + 2 * cfg.release_gap)
                self.hold(data, cfg.release_time)
                for _ in range(round(cfg.release_time / cfg.control_dt)):  # still on a finger?
                    if not self.gripper.objects_on_fingers(data):
                        break
                    self._physics(data)
                self.set_opening(data, robot.GRIPPER_MAX_OPENING)
            else:
                self.set_opening(data, robot.GRIPPER_MAX_OPENING)
        else:
            # Back off along the approach axis before going home, so we don't drag the pile.
            here = self._tcp(data)
            back = pose_matrix(here[:3, :3], here[:3, 3] - cfg.retreat_distance * here[:3, 2])
            self._enter("retreat")
            self.move_to(data, back, sp.approach, "retreat")
            self.set_opening(data, robot.GRIPPER_MAX_OPENING)
        self._enter("home")
        self.move_joints(data, robot.HOME_QPOS)
        self._phase = None
        return ExecutionResult(reached=reached, blocked_in=blocked_in, in_hand_closed=in_closed,
                               in_hand_lifted=in_lifted, in_hand_at_bin=in_bin, final_opening=opening,
                               sim_time=data.time - t_start, failure=failure, hit=hit)
