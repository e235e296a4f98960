"""Panda model: kinematics against the published DH table, servo tracking, home pose, groups."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from simbench.world import robot

# Franka modified (Craig) DH rows (a_{i-1}, d_i, alpha_{i-1}) for joints 1..7, then the flange.
DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
]
FLANGE_D = 0.107


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh_flange(q: np.ndarray) -> np.ndarray:
    """link0 -> flange transform: prod RotX(alpha) TransX(a) RotZ(q) TransZ(d)."""
    t = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        t = t @ _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(qi) @ _trans(0, 0, d)
    return t @ _trans(0, 0, FLANGE_D)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return robot.robot_spec().compile()


def test_flange_fk_matches_dh(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link0")
    rng = np.random.default_rng(0)
    pos_err, rot_err = 0.0, 0.0
    for _ in range(20):
        q = rng.uniform(robot.ARM_LOWER, robot.ARM_UPPER)
        data.qpos[ids.arm_qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        r_base = data.xmat[base].reshape(3, 3)
        p = r_base.T @ (data.site_xpos[ids.flange_site] - data.xpos[base])
        r = r_base.T @ data.site_xmat[ids.flange_site].reshape(3, 3)
        t = dh_flange(q)
        pos_err = max(pos_err, float(np.linalg.norm(p - t[:3, 3])))
        rot_err = max(rot_err, float(np.abs(r - t[:3, :3]).max()))
    assert pos_err < 1e-3, pos_err
    assert rot_err < 1e-3, rot_err


def test_tcp_and_camera_frames(model: mujoco.MjModel) -> None:
    """TCP 0.1325 m out along the flange z; hand turned -pi/4; camera looks along approach."""
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    data.qpos[ids.arm_qpos_adr] = robot.HOME_QPOS
    mujoco.mj_forward(model, data)  # cameras are placed in mj_camlight, not mj_kinematics
    rf = data.site_xmat[ids.flange_site].reshape(3, 3)
    rt = data.site_xmat[ids.tcp_site].reshape(3, 3)
    offset = rf.T @ (data.site_xpos[ids.tcp_site] - data.site_xpos[ids.flange_site])
    np.testing.assert_allclose(offset, [0, 0, robot.TCP_OFFSET], atol=1e-9)
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    np.testing.assert_allclose(rf.T @ rt, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-6)
    rc = data.cam_xmat[ids.wrist_camera].reshape(3, 3)
    np.testing.assert_allclose(-rc[:, 2], rt[:, 2], atol=1e-6)  # view axis = approach
    np.testing.assert_allclose(rc[:, 0], rt[:, 1], atol=1e-6)  # image right = closing axis
    np.testing.assert_allclose(rc[:, 1], rt[:, 0], atol=1e-6)  # image up = tcp x
    pads = data.geom_xpos[ids.pad_geoms]
    np.testing.assert_allclose(pads.mean(axis=0), data.site_xpos[ids.tcp_site], atol=1e-9)
    np.testing.assert_allclose(model.geom_size[ids.pad_geoms, 2], robot.PAD_LENGTH / 2)
    np.testing.assert_allclose(model.geom_size[ids.pad_geoms, 0], robot.PAD_WIDTH / 2)
    assert robot.TCP_OFFSET + robot.PAD_LENGTH / 2 == pytest.approx(robot.FINGERTIP_OFFSET)
    assert model.cam_fovy[ids.wrist_camera] == pytest.approx(np.rad2deg(2 * np.arctan(240 / 615)), abs=0.05)


def test_home_pose_looks_down_at_workspace(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    assert np.all(robot.HOME_QPOS >= robot.ARM_LOWER) and np.all(robot.HOME_QPOS <= robot.ARM_UPPER)
    data.qpos[ids.arm_qpos_adr] = robot.HOME_QPOS
    mujoco.mj_forward(model, data)
    p = data.cam_xpos[ids.wrist_camera]
    view = -data.cam_xmat[ids.wrist_camera].reshape(3, 3)[:, 2]
    assert view @ np.array([0, 0, -1.0]) > np.cos(np.deg2rad(0.5))
    assert 0.45 <= p[2] <= 0.55
    centre = p + view * (p[2] / -view[2])  # optical axis meets the table plane z = 0
    np.testing.assert_allclose(centre[:2], [0.5, 0.0], atol=0.01)
    assert data.ncon == 0  # no self-contact at home


def test_geom_group_convention(model: mujoco.MjModel) -> None:
    """Visual geoms (group 1) never collide; colliding geoms are hidden in group 3."""
    visual = model.geom_group == 1
    assert visual.any() and np.all(model.geom_contype[visual] == 0)
    assert np.all(model.geom_conaffinity[visual] == 0)
    colliding = (model.geom_contype | model.geom_conaffinity) != 0
    assert colliding.any() and np.all(model.geom_group[colliding] == 3)


def test_position_servos_track_steps(model: mujoco.MjModel) -> None:
    """A 0.2 rad step on each joint settles (within 5 %) in 1 s with < 10 % overshoot."""
    data = mujoco.MjData(model)
    ids = robot.RobotIds.from_model(model)
    n = round(1.0 / model.opt.timestep)
    for j in range(7):
        mujoco.mj_resetData(model, data)
        q0 = robot.HOME_QPOS.copy()
        step = 0.2 if q0[j] + 0.2 < robot.ARM_UPPER[j] else -0.2
        data.qpos[ids.arm_qpos_adr] = q0
        target = q0.copy()
        target[j] += step
        data.ctrl[ids.arm_actuators] = target
        x = np.empty(n)
        for i in range(n):
            mujoco.mj_step(model, data)
            x[i] = (data.qpos[ids.arm_qpos_adr[j]] - q0[j]) / step
        assert x.max() < 1.10, (j, x.max())
        assert np.all(np.abs(x[int(0.8 * n):] - 1.0) < 0.05), (j, x[-1])
