"""Differential inverse kinematics for the Panda with mink.

The IK runs on its own *kinematic* model: the robot plus the table top, nothing else. It never
touches the physics state; the executor reads the measured arm configuration, asks for a
joint target, and the position actuators track it through physics.

Each step solves the mink QP

    min_v  Σ_tasks ‖J_i v − α_i e_i‖²_W  +  λ‖v‖²
    s.t.   joint limits, |v| ≤ v_max, hand–table distance ≥ d_min,

with a ``FrameTask`` on the ``tcp`` site (the 2F-85 pad centre), a low-weight ``PostureTask``
pulling toward the observation pose (it resolves the Panda's redundant 7th DoF), and the
finger joints frozen (the gripper is driven separately).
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
SPEED_FRACTION = 0.6


@dataclass(frozen=True)
class IKConfig:
    position_cost: float = 1.0
    orientation_cost: float = 0.5
    posture_cost: float = 1e-2
    damping: float = 1e-3  # Levenberg–Marquardt style regulariser λ of the QP
    table_clearance: float = 0.008  # minimum hand–table distance (m)
    position_tolerance: float = 0.004  # a target counts as reached within 4 mm ...
    rotation_tolerance: float = np.deg2rad(3.0)  # ... and 3 degrees


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # arm joint angles (7,)
    position_error: float  # metres
    rotation_error: float  # radians
    converged: bool


def _pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    R = T_a[:3, :3].T @ T_b[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
    return dp, angle


class PandaIK:
    """mink IK on a kinematic copy of the robot and the table top."""

    def __init__(self, table_height: float = 0.0, config: IKConfig | None = None) -> None:
        self.config = config or IKConfig()
        spec = robot.robot_spec()
        spec.worldbody.add_geom(name="ik_table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.5, 1.5, 0.02],
                                pos=[0.5, 0.0, table_height - 0.02], group=3)
        self.model = spec.compile()
        self.ids = robot.RobotIds.from_model(self.model)
        self.configuration = mink.Configuration(self.model)
        cfg = self.config
        self.tcp_task = mink.FrameTask(robot.TCP_SITE, "site", position_cost=cfg.position_cost,
                                       orientation_cost=cfg.orientation_cost, lm_damping=1.0)
        self.posture_task = mink.PostureTask(self.model, cost=cfg.posture_cost)
        q_home = self._full_q(robot.HOME_QPOS)
        self.posture_task.set_target(q_home)
        arm_dofs = set(int(d) for d in self.ids.arm_dof_adr)
        self.frozen = [d for d in range(self.model.nv) if d not in arm_dofs]
        speeds = {name: float(v) for name, v in zip(robot.ARM_JOINTS, PANDA_MAX_JOINT_SPEED * SPEED_FRACTION)}
        hand_geoms = [g for g in mink.get_subtree_geom_ids(self.model, self.ids.hand_body)
                      if self.model.geom_contype[g] or self.model.geom_conaffinity[g]]
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, speeds),
            mink.CollisionAvoidanceLimit(self.model, [(hand_geoms, ["ik_table"])],
                                         minimum_distance_from_collisions=cfg.table_clearance,
                                         collision_detection_distance=0.05),
        ]

    def _full_q(self, q_arm: np.ndarray) -> np.ndarray:
        q = self.model.qpos0.copy()
        q[self.ids.arm_qpos_adr] = q_arm
        return q

    def tcp_pose(self, q_arm: np.ndarray) -> np.ndarray:
        """Forward kinematics: world pose (4×4) of the tcp site at arm angles ``q_arm``."""
        self.configuration.update(self._full_q(q_arm))
        return self.configuration.get_transform_frame_to_world(robot.TCP_SITE, "site").as_matrix()

    def step(self, q_arm: np.ndarray, target: np.ndarray, dt: float) -> np.ndarray:
        """One differential-IK step from ``q_arm`` toward the 4×4 ``target``; returns new angles."""
        self.configuration.update(self._full_q(q_arm))
        self.tcp_task.set_target(mink.SE3.from_matrix(target))
        constraints = [mink.DofFreezingTask(self.model, dof_indices=self.frozen)] if self.frozen else None
        v = mink.solve_ik(self.configuration, [self.tcp_task, self.posture_task], dt, "daqp",
                          damping=self.config.damping, limits=self.limits, constraints=constraints)
        self.configuration.integrate_inplace(v, dt)
        return self.configuration.q[self.ids.arm_qpos_adr].copy()

    def solve(self, target: np.ndarray, q_start: np.ndarray, max_iters: int = 300,
              dt: float = 0.02) -> IKResult:
        """Iterate differential IK to convergence (the kinematic reachability check)."""
        q = np.asarray(q_start, dtype=float).copy()
        cfg = self.config
        for _ in range(max_iters):
            q_new = self.step(q, target, dt)
            done = np.max(np.abs(q_new - q)) < 1e-5
            q = q_new
            dp, dr = _pose_error(self.tcp_pose(q), target)
            if (dp < cfg.position_tolerance and dr < cfg.rotation_tolerance) or done:
                break
        dp, dr = _pose_error(self.tcp_pose(q), target)
        return IKResult(q=q, position_error=dp, rotation_error=dr,
                        converged=dp < cfg.position_tolerance and dr < cfg.rotation_tolerance)
