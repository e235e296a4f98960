"""2F-85 gripper: stroke, and holding a 0.5 kg box through a 20 cm lift without slip."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from simbench.world import robot
from simbench.world.materials import PAD_FRICTION

BOX_HALF = (0.03, 0.03, 0.04)  # 60 x 60 x 80 mm, resting on the table top z = 0
BOX_MASS = 0.5
BOX_XY = (0.5, 0.0)
# TCP pointing down, fingers closing along the base y axis (tcp x = +x, y = -y, z = -z).
R_DOWN = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])


def _hold_scene() -> mujoco.MjModel:
    """Robot + table (top at z=0) + a free 0.5 kg box in front of the robot."""
    spec = robot.robot_spec()
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.4, 0.5, 0.02],
                            pos=[0.5, 0, -0.02], friction=[0.6, 0.005, 0.0001])
    body = spec.worldbody.add_body(name="box", pos=[*BOX_XY, BOX_HALF[2]])
    body.add_freejoint()
    body.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(BOX_HALF), mass=BOX_MASS,
                  friction=[0.8, 0.005, 0.0001], group=3)
    return spec.compile()


def _ik(model: mujoco.MjModel, ids: robot.RobotIds, pos: np.ndarray, rot: np.ndarray,
        q: np.ndarray) -> np.ndarray:
    """Damped least-squares IK of the TCP pose, kinematics only (a scratch MjData)."""
    data = mujoco.MjData(model)
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    quat, err_rot = np.zeros(4), np.zeros(3)
    for _ in range(200):
        data.qpos[ids.arm_qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        r = data.site_xmat[ids.tcp_site].reshape(3, 3)
        mujoco.mju_mat2Quat(quat, (rot @ r.T).ravel())
        mujoco.mju_quat2Vel(err_rot, quat, 1.0)
        err = np.concatenate([pos - data.site_xpos[ids.tcp_site], err_rot])
        if np.linalg.norm(err) < 1e-7:
            break
        mujoco.mj_jacSite(model, data, jp, jr, ids.tcp_site)
        jac = np.vstack([jp, jr])[:, ids.arm_dof_adr]
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err)
        q = np.clip(q, robot.ARM_LOWER, robot.ARM_UPPER)
    assert np.linalg.norm(err) < 1e-5, "IK did not converge"
    return q


def _run(model: mujoco.MjModel, data: mujoco.MjData, ids: robot.RobotIds, seconds: float,
         q_from: np.ndarray | None = None, q_to: np.ndarray | None = None) -> None:
    """Step for ``seconds``; if given, move the arm targets q_from -> q_to (smoothstep, 80 %)."""
    n = round(seconds / model.opt.timestep)
    for i in range(n):
        if q_from is not None and q_to is not None:
            s = min(1.0, (i + 1) / (0.8 * n))
            s = 3 * s**2 - 2 * s**3
            data.ctrl[ids.arm_actuators] = (1 - s) * q_from + s * q_to
        mujoco.mj_step(model, data)


def _box_in_tcp(data: mujoco.MjData, ids: robot.RobotIds, box: int) -> np.ndarray:
    r = data.site_xmat[ids.tcp_site].reshape(3, 3)
    return r.T @ (data.xpos[box] - data.site_xpos[ids.tcp_site])


def test_open_and_close_empty() -> None:
    model = robot.robot_spec().compile()
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    data.qpos[ids.arm_qpos_adr] = robot.HOME_QPOS
    data.ctrl[ids.arm_actuators] = robot.HOME_QPOS
    robot.set_finger_qpos(model, data, 0.04)
    data.ctrl[ids.gripper_actuator] = robot.GRIPPER_MAX_OPENING
    _run(model, data, ids, 1.0)
    opened = robot.gripper_opening(model, data)
    assert abs(opened - 0.085) < 0.002, opened
    assert data.ten_length[ids.gripper_tendon] == pytest.approx(opened, abs=1e-4)
    data.ctrl[ids.gripper_actuator] = 0.0
    _run(model, data, ids, 1.5)
    closed = robot.gripper_opening(model, data)
    assert closed < 0.002, closed
    q_left, q_right = data.qpos[ids.finger_qpos_adr]
    assert abs(q_left - q_right) < 1e-4  # fingers coupled


@pytest.mark.parametrize("pad_mu", [None, min(PAD_FRICTION.values())], ids=["model-pad", "lowest-material"])
def test_hold_box_through_lift(pad_mu: float | None) -> None:
    """Grasp a 0.5 kg, 60 mm box, lift 20 cm, hold 2 s: the box moves < 5 mm in the grasp,
    with the model's pad friction and with the lowest pad-object value (glass, glaze: 0.6)."""
    model = _hold_scene()
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    if pad_mu is not None:
        model.geom_friction[ids.pad_geoms, 0] = pad_mu
    box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")

    # Pads (35 mm long, centred on the TCP) grip the box 10 mm above its centre: the
    # fingertips stay 32 mm above the table and the palm 17 mm above the box top.
    z_grasp = 0.05
    q_pre = _ik(model, ids, np.array([*BOX_XY, 0.20]), R_DOWN, robot.HOME_QPOS.copy())
    q_grasp = _ik(model, ids, np.array([*BOX_XY, z_grasp]), R_DOWN, q_pre)
    q_lift = _ik(model, ids, np.array([*BOX_XY, z_grasp + 0.20]), R_DOWN, q_grasp)

    data.qpos[ids.arm_qpos_adr] = robot.HOME_QPOS
    data.ctrl[ids.arm_actuators] = robot.HOME_QPOS
    robot.set_finger_qpos(model, data, robot.GRIPPER_MAX_OPENING)
    data.ctrl[ids.gripper_actuator] = robot.GRIPPER_MAX_OPENING
    mujoco.mj_forward(model, data)

    _run(model, data, ids, 1.0, robot.HOME_QPOS, q_pre)
    _run(model, data, ids, 1.0, q_pre, q_grasp)
    _run(model, data, ids, 0.3)
    data.ctrl[ids.gripper_actuator] = 0.0  # close at full (force-limited) grip
    _run(model, data, ids, 1.0)
    width = robot.gripper_opening(model, data)
    assert 0.058 < width < 0.0605, width  # squeezing the 60 mm box, little sink
    assert abs(data.actuator_force[ids.gripper_actuator]) == pytest.approx(100.0, rel=0.01)
    rel_grasped = _box_in_tcp(data, ids, box)

    _run(model, data, ids, 1.5, q_grasp, q_lift)
    rel_lifted = _box_in_tcp(data, ids, box)
    _run(model, data, ids, 2.0)
    rel_held = _box_in_tcp(data, ids, box)

    lifted = data.xpos[box][2] - BOX_HALF[2]
    slip_lift = float(np.linalg.norm(rel_lifted - rel_grasped))
    slip_total = float(np.linalg.norm(rel_held - rel_grasped))
    print(f"pad mu {model.geom_friction[ids.pad_geoms[0], 0]:.2f}: lifted {lifted * 1e3:.1f} mm, slip: lift {slip_lift * 1e3:.2f} mm, "
          f"lift + 2 s hold {slip_total * 1e3:.2f} mm")
    assert lifted > 0.19
    assert slip_total < 0.005
