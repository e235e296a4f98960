"""Differential inverse kinematics for the Panda with mink.

The IK runs on its own *kinematic* model: the robot plus the table top, nothing else. It never
touches the physics state; the executor keeps a joint *reference* that the IK advances every
control step, and the position actuators track that reference through physics.

Each step solves the mink QP

    min_v  Σ_tasks ‖J_i v − α_i e_i‖²_W  +  λ‖v‖²
    s.t.   joint limits, |v| ≤ v_max, hand–table distance ≥ d_min,

with a ``FrameTask`` on the ``tcp`` site (the 2F-85 pad centre) and a low-weight
``PostureTask`` pulling toward the observation pose (it resolves the Panda's redundant 7th DoF).

The kinematic copy has the finger joints removed and the fingers welded *fully open*: the
gripper is driven separately, the IK only needs the hand's collision shape, and open fingers
are its widest (most conservative) extent. With only the 7 arm dofs left there is no finger
coupling equality, no dof-freezing constraint, and a 7-variable QP (cheaper every step;
measured numbers in the executor's module docstring).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from simbench.world import robot

# Panda joint velocity limits (rad/s), Franka datasheet: 2.175 for joints 1-4, 2.61 for 5-7.
# We use 60 % of them: the arm moves through physics and should not whip objects around.
PANDA_MAX_JOINT_SPEED = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
SPEED_FRACTION = 0.8


@dataclass(frozen=True)
class IKConfig:
    position_cost: float = 1.0
    orientation_cost: float = 0.5
    # The posture task only has to pick one arm configuration out of the 1-D redundancy (in
    # that direction nothing else competes, so a small cost suffices); 1e-3 keeps its pull on
    # the TCP negligible (the 50 Hz reference settles to < 1 mm of the target; measured).
    posture_cost: float = 1e-3
    damping: float = 1e-3  # Levenberg–Marquardt style regulariser λ of the QP
    table_clearance: float = 0.005  # minimum hand–table distance (m) the IK keeps
    # solve() calls a target reached within 2 mm and 2 degrees. Stricter than the executor's
    # acceptance of a grasp (5 mm, 3 degrees) so that what the check passes the executor
    # reaches; looser let through poses needing joint 7 beyond its limit, where the arm ends
    # 3-4 mm short (measured) and the grasp of the flipped (equivalent) pose would be fine.
    position_tolerance: float = 0.002
    rotation_tolerance: float = float(np.deg2rad(2.0))
    # Reachability check (solve): one iteration moves each joint at most v_max · solve_dt; with
    # 0.1 s that is 0.13–0.16 rad, so a full turn of the wrist takes ~20 iterations while the
    # linearisation stays good. Converges in 5–25 iterations for workspace poses.
    solve_dt: float = 0.1
    solve_max_iters: int = 80
    # The hand–table constraint only exists for pairs closer than this; it must exceed the
    # largest hand move of one iteration (≤ ~0.17 rad × 0.8 m at solve_dt), or one step can
    # jump into the table before the constraint sees it.
    collision_detection: float = 0.15


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # arm joint angles (7,)
    position_error: float  # metres
    rotation_error: float  # radians
    converged: bool


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(position distance m, rotation angle rad) between two 4×4 poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    R = T_a[:3, :3].T @ T_b[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
    return dp, angle


_pose_error = pose_error  # old private name


def kinematic_spec(table_height: float = 0.0) -> mujoco.MjSpec:
    """Robot spec with the fingers welded open and a table box (top at ``table_height``)."""
    spec = robot.robot_spec()
    half_open = robot.GRIPPER_MAX_OPENING / 2
    for name in robot.FINGER_JOINTS:
        joint = spec.joint(name)
        body = joint.parent
        # A slide of q along the finger's local y (hinge-free body: pos += R_body · (0, q, 0)).
        quat = np.asarray(body.quat, dtype=float)
        offset = np.zeros(3)
        mujoco.mju_rotVecQuat(offset, np.array([0.0, half_open, 0.0]), quat)
        body.pos = np.asarray(body.pos, dtype=float) + offset
        spec.delete(joint)
    for eq in list(spec.equalities):
        spec.delete(eq)
    for act in list(spec.actuators):
        spec.delete(act)
    for ten in list(spec.tendons):
        spec.delete(ten)
    spec.worldbody.add_geom(name="ik_table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.5, 1.5, 0.02],
                            pos=[0.5, 0.0, table_height - 0.02], group=3)
    return spec


class _TableClearance(mink.CollisionAvoidanceLimit):
    """Hand–table clearance as a bound on the *displacement* of one IK step.

    mink 1.3.0 bounds the normal displacement ``J_n Δq`` of a pair by ``gain · (d − d_min) / dt``
    (a velocity bound), while its QP variable is ``Δq = v · dt`` (compare ``VelocityLimit``:
    ``|Δq| ≤ v_max · dt``). The bound is thus ``1/dt`` too loose (×50 at 50 Hz, ×10 in
    ``solve``) and one step could pass the table: a TCP target 3 cm below the table top was
    met to 6 mm below with the fingertips 2.4 cm inside. Evaluating at ``dt = 1`` restores
    ``Δd ≤ gain · (d − d_min)``: each step closes at most ``gain`` of the remaining margin.
    Still linearised (one witness point per pair): held against the table by an unreachable
    target the hand creeps ~0.04 mm per step (measured), so it is a guard, not an exact wall.
    """

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        del dt
        return super().compute_qp_inequalities(configuration, 1.0)


class PandaIK:
    """mink IK on a kinematic copy of the robot (7 arm dofs) and the table top."""

    def __init__(self, table_height: float = 0.0, config: IKConfig | None = None) -> None:
        self.config = cfg = config or IKConfig()
        self.model = kinematic_spec(table_height).compile()
        assert self.model.nq == self.model.nv == len(robot.ARM_JOINTS)
        self.tcp_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, robot.TCP_SITE)
        self.configuration = mink.Configuration(self.model, robot.HOME_QPOS.copy())
        self.tcp_task = mink.FrameTask(robot.TCP_SITE, "site", position_cost=cfg.position_cost,
                                       orientation_cost=cfg.orientation_cost, lm_damping=1.0)
        self.posture_task = mink.PostureTask(self.model, cost=cfg.posture_cost)
        self.posture_task.set_target(robot.HOME_QPOS.copy())
        self.tasks = [self.tcp_task, self.posture_task]
        speeds = {n: float(v) for n, v in zip(robot.ARM_JOINTS, PANDA_MAX_JOINT_SPEED * SPEED_FRACTION)}
        hand = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, robot.HAND_BODY)
        hand_geoms = [g for g in mink.get_subtree_geom_ids(self.model, hand)
                      if self.model.geom_contype[g] or self.model.geom_conaffinity[g]]
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, speeds),
            _TableClearance(self.model, [(hand_geoms, ["ik_table"])],
                            minimum_distance_from_collisions=cfg.table_clearance,
                            collision_detection_distance=cfg.collision_detection),
        ]

    def set_posture(self, q_arm: np.ndarray | None = None) -> None:
        """Joint configuration the redundancy is pulled toward (default: the home pose).

        The executor points it at the reachability check's grasp solution during the approach:
        differential IK follows the Cartesian path greedily, and without a hint its elbow
        drifts toward a configuration where joint 7 reaches its limit before the grasp
        orientation (seen on oracle grasps: the reference stopped 16 mm short).
        """
        self.posture_task.set_target(robot.HOME_QPOS.copy() if q_arm is None else np.asarray(q_arm, float))

    def _set(self, q_arm: np.ndarray) -> None:
        self.configuration.update(np.asarray(q_arm, dtype=float))

    def current_tcp(self) -> np.ndarray:
        """TCP pose (4×4) at the configuration of the last ``step``/``tcp_pose`` call."""
        d = self.configuration.data
        T = np.eye(4)
        T[:3, :3] = d.site_xmat[self.tcp_site].reshape(3, 3)
        T[:3, 3] = d.site_xpos[self.tcp_site]
        return T

    def tcp_pose(self, q_arm: np.ndarray) -> np.ndarray:
        """Forward kinematics: world pose (4×4) of the tcp site at arm angles ``q_arm``."""
        self._set(q_arm)
        return self.current_tcp()

    def step(self, q_arm: np.ndarray, target: np.ndarray, dt: float) -> np.ndarray:
        """One differential-IK step from ``q_arm`` toward the 4×4 ``target``; returns new angles.

        Joint speeds stay within the velocity limit over ``dt``; afterwards ``current_tcp()`` is
        the TCP pose at the returned angles (no second forward-kinematics pass needed).
        """
        self._set(q_arm)
        self.tcp_task.set_target(mink.SE3.from_matrix(target))
        v = mink.solve_ik(self.configuration, self.tasks, dt, "daqp", damping=self.config.damping,
                          limits=self.limits)
        self.configuration.integrate_inplace(v, dt)
        return self.configuration.q.copy()

    def solve(self, target: np.ndarray, q_start: np.ndarray, max_iters: int | None = None,
              dt: float | None = None) -> IKResult:
        """Iterate differential IK to convergence (the kinematic reachability check)."""
        cfg = self.config
        dt = cfg.solve_dt if dt is None else dt
        posture = self.posture_task.target_q
        self.set_posture()  # the check is always against the home-pose redundancy resolution
        q = np.asarray(q_start, dtype=float).copy()
        dp, dr = pose_error(self.tcp_pose(q), target)
        for _ in range(cfg.solve_max_iters if max_iters is None else max_iters):
            if dp < 0.2 * cfg.position_tolerance and dr < 0.2 * cfg.rotation_tolerance:
                break
            q_new = self.step(q, target, dt)
            stalled = np.max(np.abs(q_new - q)) < 1e-6
            q = q_new
            dp, dr = pose_error(self.current_tcp(), target)
            if stalled:
                break
        self.set_posture(posture)
        return IKResult(q=q, position_error=dp, rotation_error=dr,
                        converged=dp < cfg.position_tolerance and dr < cfg.rotation_tolerance)
