"""Pick-and-place execution through physics: IK targets tracked by joint position actuators.

One call of :meth:`PickPlaceExecutor.execute` performs DESIGN §4 step 4 for one grasp:

1. pre-shape the gripper to the grasp width (plus clearance);
2. translate the TCP to the pre-grasp point keeping the initial orientation, rotate to the
   grasp orientation, advance along the approach axis to the grasp pose;
3. close until the fingers stall (the actuator keeps its force limit, as the 2F-85 does);
4. lift straight up, return to the initial pose, move over the bin, open, return.

Every control step (``control_dt``) the differential IK turns the interpolated Cartesian target
into joint targets, written to the position actuators, and physics advances ``n_substeps``
steps. The executor only *observes* which objects touch the pads at each checkpoint; it never
moves objects itself. The judge (``judge.py``) turns those observations into an outcome.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from simbench.control.ik import PandaIK
from simbench.control.motion import Segment, SpeedLimits, pose, translate_then_rotate
from simbench.world import robot


class SimulationError(RuntimeError):
    """Physics diverged (NaN state or a MuJoCo warning); the episode cannot go on."""


@dataclass(frozen=True)
class ExecutorConfig:
    control_dt: float = 0.02  # 50 Hz IK / actuator targets
    pregrasp_distance: float = 0.10  # m back along the approach axis
    lift_height: float = 0.20  # m straight up after closing
    width_clearance: float = 0.02  # pre-shape opening = grasp width + this (m)
    speeds: SpeedLimits = field(default_factory=SpeedLimits)
    close_speed: float = 0.10  # m/s of opening change; 2F-85 closes at 20-150 mm/s (Robotiq spec)
    stall_speed: float = 0.004  # m/s: fingers slower than this have stalled ...
    stall_time: float = 0.10  # ... for this long
    max_close_time: float = 1.5
    settle_time: float = 0.4  # s waited after opening over the bin, for the object to land
    blocked_error: float = 0.03  # m of TCP tracking error that means the arm is blocked ...
    blocked_time: float = 0.25  # ... for this long (a collision)
    bin_clearance: float = 0.15  # TCP height above the bin rim when releasing (m)


@dataclass
class Timings:
    physics_s: float = 0.0
    ik_s: float = 0.0


@dataclass(frozen=True)
class ExecutionResult:
    """What happened, as observations for the judge."""

    reached: bool  # the grasp pose was reached without being blocked
    blocked_in: str  # motion segment where the arm got blocked ("" if never)
    in_hand_closed: tuple[int, ...]  # objects touching both pads after closing
    in_hand_lifted: tuple[int, ...]  # ... after the lift
    in_hand_at_bin: tuple[int, ...]  # ... over the bin, before opening
    final_opening: float  # pad separation when the close stalled (m)
    sim_time: float


class PickPlaceExecutor:
    """Runs grasps on one scene's physics model; reuse it across attempts and trials."""

    def __init__(self, model: mujoco.MjModel, geom_object: np.ndarray, bin_center: tuple[float, float],
                 bin_rim_height: float, table_height: float = 0.0,
                 config: ExecutorConfig | None = None) -> None:
        self.model = model
        self.config = config or ExecutorConfig()
        self.ids = robot.RobotIds.from_model(model)
        self.ik = PandaIK(table_height=table_height)
        self.geom_object = geom_object
        self.n_substeps = max(1, int(round(self.config.control_dt / model.opt.timestep)))
        self.home_tcp = self.ik.tcp_pose(robot.HOME_QPOS)
        self.bin_pose = pose(self.home_tcp[:3, :3], np.array(
            [bin_center[0], bin_center[1], bin_rim_height + self.config.bin_clearance]))
        self.pad_geoms = [{int(self.ids.pad_geoms[0])}, {int(self.ids.pad_geoms[1])}]
        self.timings = Timings()

    # -- low level --------------------------------------------------------------------------
    def _arm_q(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.ids.arm_qpos_adr].copy()

    def _physics(self, data: mujoco.MjData) -> None:
        t0 = time.perf_counter()
        mujoco.mj_step(self.model, data, nstep=self.n_substeps)
        self.timings.physics_s += time.perf_counter() - t0
        if not np.all(np.isfinite(data.qpos)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise SimulationError("physics diverged (non-finite state or bad acceleration)")

    def _tcp(self, data: mujoco.MjData) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = data.site_xmat[self.ids.tcp_site].reshape(3, 3)
        T[:3, 3] = data.site_xpos[self.ids.tcp_site]
        return T

    def follow(self, data: mujoco.MjData, segment: Segment) -> bool:
        """Track one Cartesian segment; False when the arm was blocked (a collision)."""
        cfg = self.config
        q_cmd = data.ctrl[self.ids.arm_actuators].copy()
        blocked_for, t = 0.0, 0.0
        steps = int(np.ceil(segment.duration / cfg.control_dt)) + int(0.3 / cfg.control_dt)
        for _ in range(steps):
            t += cfg.control_dt
            target = segment.at(t)
            t0 = time.perf_counter()
            q_cmd = self.ik.step(q_cmd, target, cfg.control_dt)
            self.timings.ik_s += time.perf_counter() - t0
            data.ctrl[self.ids.arm_actuators] = q_cmd
            self._physics(data)
            err = np.linalg.norm(self._tcp(data)[:3, 3] - target[:3, 3])
            blocked_for = blocked_for + cfg.control_dt if err > cfg.blocked_error else 0.0
            if blocked_for >= cfg.blocked_time:
                return False
        return True

    def hold(self, data: mujoco.MjData, seconds: float) -> None:
        for _ in range(max(1, int(round(seconds / self.config.control_dt)))):
            self._physics(data)

    def set_opening(self, data: mujoco.MjData, opening: float) -> None:
        data.ctrl[self.ids.gripper_actuator] = float(np.clip(opening, 0.0, robot.GRIPPER_MAX_OPENING))

    def close_until_stall(self, data: mujoco.MjData) -> float:
        """Ramp the opening command down at the closing speed until the pads stop moving."""
        cfg = self.config
        cmd = float(data.ctrl[self.ids.gripper_actuator])
        still, t, last = 0.0, 0.0, robot.gripper_opening(self.model, data)
        while t < cfg.max_close_time:
            cmd = max(0.0, cmd - cfg.close_speed * cfg.control_dt)
            data.ctrl[self.ids.gripper_actuator] = cmd
            self._physics(data)
            t += cfg.control_dt
            now = robot.gripper_opening(self.model, data)
            speed = abs(now - last) / cfg.control_dt
            last = now
            still = still + cfg.control_dt if (speed < cfg.stall_speed and cmd < now) else 0.0
            if still >= cfg.stall_time or (cmd == 0.0 and now < 0.002):
                break
        # Keep squeezing at the actuator's force limit, as the real gripper does.
        data.ctrl[self.ids.gripper_actuator] = 0.0
        return last

    def objects_in_hand(self, data: mujoco.MjData) -> tuple[int, ...]:
        """Objects touching both pads (finger geoms) right now."""
        touching: list[set[int]] = [set(), set()]
        for c in data.contact[: data.ncon]:
            for side in (0, 1):
                for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                    if a in self.pad_geoms[side] and self.geom_object[b] >= 0:
                        touching[side].add(int(self.geom_object[b]))
        return tuple(sorted(touching[0] & touching[1]))

    # -- the pick-and-place sequence --------------------------------------------------------
    def execute(self, data: mujoco.MjData, grasp_tcp: np.ndarray, width: float) -> ExecutionResult:
        """Run the full DESIGN §4 motion for a TCP grasp pose (4×4, world) and opening."""
        cfg = self.config
        t_start = data.time
        approach = grasp_tcp[:3, 2]
        pregrasp = pose(grasp_tcp[:3, :3], grasp_tcp[:3, 3] - cfg.pregrasp_distance * approach)
        self.set_opening(data, width + cfg.width_clearance)
        blocked_in = ""
        for seg in translate_then_rotate(self._tcp(data), pregrasp, grasp_tcp, cfg.speeds):
            if not self.follow(data, seg):
                blocked_in = seg.name
                break
        reached = not blocked_in
        in_closed: tuple[int, ...] = ()
        in_lifted: tuple[int, ...] = ()
        in_bin: tuple[int, ...] = ()
        opening = robot.gripper_opening(self.model, data)
        if reached:
            opening = self.close_until_stall(data)
            in_closed = self.objects_in_hand(data)
            here = self._tcp(data)
            lifted = pose(here[:3, :3], here[:3, 3] + np.array([0, 0, cfg.lift_height]))
            self.follow(data, Segment.between(here, lifted, cfg.speeds.approach * 2, cfg.speeds.angular, "lift"))
            in_lifted = self.objects_in_hand(data)
            self.follow(data, Segment.between(self._tcp(data), self.home_tcp, cfg.speeds.linear,
                                              cfg.speeds.angular, "return"))
            self.follow(data, Segment.between(self._tcp(data), self.bin_pose, cfg.speeds.linear,
                                              cfg.speeds.angular, "to_bin"))
            in_bin = self.objects_in_hand(data)
            self.set_opening(data, robot.GRIPPER_MAX_OPENING)
            self.hold(data, cfg.settle_time)
        else:
            # Back off along the approach axis before going home, so we don't drag the pile.
            here = self._tcp(data)
            back = pose(here[:3, :3], here[:3, 3] - 0.08 * here[:3, 2])
            self.follow(data, Segment.between(here, back, cfg.speeds.approach, cfg.speeds.angular, "retreat"))
            self.set_opening(data, robot.GRIPPER_MAX_OPENING)
        self.follow(data, Segment.between(self._tcp(data), self.home_tcp, cfg.speeds.linear,
                                          cfg.speeds.angular, "home"))
        self.hold(data, 0.2)
        return ExecutionResult(reached=reached, blocked_in=blocked_in, in_hand_closed=in_closed,
                               in_hand_lifted=in_lifted, in_hand_at_bin=in_bin, final_opening=opening,
                               sim_time=data.time - t_start)
