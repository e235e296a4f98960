"""The Panda + Robotiq 2F-85 + wrist camera model: file path, names, home pose, helpers.

The MJCF lives in ``simbench/assets/robot/panda_2f85.xml`` (see its header for the sources of all
numbers). Frames used across simbench:

- ``flange`` site: the Panda flange (link7 frame + 0.107 m along z).
- ``tcp`` site: midway between the 2F-85 pad centres, 0.1325 m from the flange along the
  approach axis. Axes: z = approach (out of the gripper), y = closing axis (right pad -> left
  pad), x = y x z. The hand is mounted rotated -pi/4 about the flange z (Franka-hand convention).
- ``wrist`` camera: 0.065 m along tcp +x from the approach axis, optical centre 0.085 m behind
  the TCP (0.0475 m from the flange), looking along the approach axis; image right = tcp +y,
  image up = tcp +x (MuJoCo camera convention: looks along its -z, +y up).

Collision bits: robot arm geoms use contype=2/conaffinity=1 and gripper geoms 1/1, so scene
geoms must keep bit 0 (value 1) in their contype and conaffinity (the MuJoCo default) to touch
the robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from simbench.resources import package_path

ASSETS_DIR: Path = package_path("assets")
ROBOT_XML: Path = ASSETS_DIR / "robot" / "panda_2f85.xml"

ARM_JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
ARM_ACTUATORS: tuple[str, ...] = tuple(f"actuator{i}" for i in range(1, 8))
GRIPPER_ACTUATOR: str = "gripper"
GRIPPER_TENDON: str = "opening"
FINGER_JOINTS: tuple[str, str] = ("left_finger_joint", "right_finger_joint")
PAD_GEOMS: tuple[str, str] = ("left_pad", "right_pad")
HAND_BODY: str = "hand"
TCP_SITE: str = "tcp"
FLANGE_SITE: str = "flange"
WRIST_CAMERA: str = "wrist"

GRIPPER_MAX_OPENING: float = 0.085  # m, Robotiq 2F-85 stroke
PAD_LENGTH: float = 0.035  # m, pad extent along the approach axis (pad centre = TCP)
PAD_WIDTH: float = 0.022  # m, Robotiq 2F-85 pad width (along tcp x)
TCP_OFFSET: float = 0.1325  # m, flange -> TCP along the approach axis
FINGERTIP_OFFSET: float = 0.150  # m, flange -> fingertip along the approach axis

# Joint limits (rad), Franka datasheet; same order as ARM_JOINTS.
ARM_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
ARM_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])

# Observation pose: the wrist camera sits at (0.5, 0, 0.5) in the base frame looking straight
# down (optical axis -z), image up = +x (away from the robot), image right = -y, so the image
# centre is the workspace centre (0.5, 0, 0) on the table top z = 0, 0.5 m below the camera.
# The TCP is then at (0.435, 0, 0.415), approach -z, fingers closing along y. Solved offline by
# damped least squares from the Franka "ready" pose; tests/world/test_robot.py checks it.
HOME_QPOS = np.array([0.0, -0.3959, 0.0, -2.1831, 0.0, 1.7872, 0.7854])


@dataclass(frozen=True)
class RobotIds:
    """Resolved MuJoCo ids / addresses of the robot's named elements in one compiled model."""

    arm_joints: np.ndarray
    arm_qpos_adr: np.ndarray
    arm_dof_adr: np.ndarray
    arm_actuators: np.ndarray
    gripper_actuator: int
    gripper_tendon: int
    finger_joints: np.ndarray
    finger_qpos_adr: np.ndarray
    finger_dof_adr: np.ndarray
    pad_geoms: np.ndarray
    hand_body: int
    tcp_site: int
    flange_site: int
    wrist_camera: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RobotIds:
        """Look every robot name up in ``model``; raises ``KeyError`` if one is missing."""

        def ids(kind: mujoco.mjtObj, names: tuple[str, ...]) -> np.ndarray:
            return np.array([_id(model, kind, n) for n in names], dtype=np.int32)

        arm = ids(mujoco.mjtObj.mjOBJ_JOINT, ARM_JOINTS)
        fingers = ids(mujoco.mjtObj.mjOBJ_JOINT, FINGER_JOINTS)
        return cls(
            arm_joints=arm,
            arm_qpos_adr=model.jnt_qposadr[arm].astype(np.int32),
            arm_dof_adr=model.jnt_dofadr[arm].astype(np.int32),
            arm_actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_ACTUATORS),
            gripper_actuator=_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, GRIPPER_ACTUATOR),
            gripper_tendon=_id(model, mujoco.mjtObj.mjOBJ_TENDON, GRIPPER_TENDON),
            finger_joints=fingers,
            finger_qpos_adr=model.jnt_qposadr[fingers].astype(np.int32),
            finger_dof_adr=model.jnt_dofadr[fingers].astype(np.int32),
            pad_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, PAD_GEOMS),
            hand_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, HAND_BODY),
            tcp_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE),
            flange_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, FLANGE_SITE),
            wrist_camera=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, WRIST_CAMERA),
        )


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise KeyError(f"robot element {name!r} ({kind.name}) not found in model")
    return int(i)


def robot_spec() -> mujoco.MjSpec:
    """A fresh, editable spec of the robot (the scene builder adds table, bin, objects).

    The MJCF sets ``<compiler angle="radian">``: angles added to this spec are radians.
    """
    if not ROBOT_XML.is_file():
        raise FileNotFoundError(f"robot MJCF not found at {ROBOT_XML} (expected a source checkout)")
    return mujoco.MjSpec.from_file(str(ROBOT_XML))


def gripper_opening(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Measured pad-face separation (m) along the TCP closing axis, from geom poses.

    Uses ``data.geom_xpos`` / ``data.site_xmat``, so call after ``mj_forward`` / ``mj_step``.
    """
    tcp = _id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
    pads = [_id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in PAD_GEOMS]
    y_axis = data.site_xmat[tcp].reshape(3, 3)[:, 1]
    half_thickness = model.geom_size[pads, 1]  # pad box half-size along its face normal
    gap = np.dot(data.geom_xpos[pads[0]] - data.geom_xpos[pads[1]], y_axis)
    return float(gap - half_thickness.sum())


def set_finger_qpos(model: mujoco.MjModel, data: mujoco.MjData, opening: float) -> None:
    """Place both fingers (qpos only) at ``opening`` metres; clipped to the stroke."""
    q = float(np.clip(opening, 0.0, GRIPPER_MAX_OPENING)) / 2.0
    for name in FINGER_JOINTS:
        j = _id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        data.qpos[model.jnt_qposadr[j]] = q
        data.qvel[model.jnt_dofadr[j]] = 0.0
