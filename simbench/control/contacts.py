"""Who touched what: the robot part and the scene thing of a MuJoCo contact.

A blocked approach is booked as a ``collision``; to tell a bad grasp from an approach the
gripper's bulk cannot make, the executor records the first contact between the robot and
the scene in the blocked motion. Robot parts (:data:`simbench.api.records.ROBOT_PARTS`):

- ``fingertip``: a finger geom touching within :data:`FINGERTIP_BAND` of the fingertip
  along the approach axis (the fingers landing on something);
- ``pad``: a pad face elsewhere; ``finger``: the rest of a finger link;
- ``camera``: the wrist camera's housing; ``gripper``: the rest of the 2F-85 body;
- ``arm``: a Panda link.

Things: ``table``, ``bin``, ``floor``, ``object`` (with its index; the episode tells the
grasp's target from the others). Contacts of the robot with itself are not hits.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simbench.world import robot

FINGERTIP_BAND = 0.005  # m: contacts this close to the fingertip plane are "fingertip"

_PARTS = ("", "fingertip", "pad", "finger", "gripper", "camera", "arm")
_FINGERTIP, _PAD, _FINGER, _GRIPPER, _CAMERA, _ARM = 1, 2, 3, 4, 5, 6
_THINGS = ("", "table", "bin", "floor", "object")
_TABLE, _BIN, _FLOOR, _OBJECT = 1, 2, 3, 4


@dataclass(frozen=True)
class Hit:
    """One robot-scene contact: ``part`` and ``thing`` names, ``object`` index or -1."""

    part: str
    thing: str
    object: int = -1


class ContactClassifier:
    """Per-geom lookup tables of one compiled scene model (robot + table, bin, objects)."""

    def __init__(self, model: mujoco.MjModel, geom_object: np.ndarray) -> None:
        ids = robot.RobotIds.from_model(model)
        self.model = model
        self.geom_object = np.asarray(geom_object)
        self.tcp_site = ids.tcp_site
        root = model.body_rootid[model.geom_bodyid]
        robot_root = model.body_rootid[ids.hand_body]
        finger_bodies = model.jnt_bodyid[ids.finger_joints]
        part = np.zeros(model.ngeom, dtype=np.int8)
        part[root == robot_root] = _ARM
        hand_tree = np.isin(model.geom_bodyid, [ids.hand_body, *finger_bodies])
        part[hand_tree] = _GRIPPER
        part[np.isin(model.geom_bodyid, finger_bodies)] = _FINGER
        part[ids.pad_geoms] = _PAD
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wrist_camera_collision")
        if cam >= 0:
            part[cam] = _CAMERA
        self.part = part
        thing = np.zeros(model.ngeom, dtype=np.int8)
        for g in range(model.ngeom):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if part[g]:
                continue  # the robot itself: first_hit never reports it as the thing hit
            if self.geom_object[g] >= 0:
                thing[g] = _OBJECT
            elif name == "table":
                thing[g] = _TABLE
            elif name.startswith("bin"):
                thing[g] = _BIN
            else:
                thing[g] = _FLOOR  # the floor plane and anything else fixed in the world
        self.thing = thing

    def first_hit(self, data: mujoco.MjData) -> Hit | None:
        """The deepest robot-scene contact now (self-contacts of the robot ignored), or None."""
        n = data.ncon
        if n == 0:
            return None
        g = data.contact.geom[:n]
        pa, pb = self.part[g[:, 0]], self.part[g[:, 1]]
        mine = (pa > 0) ^ (pb > 0)  # exactly one side is the robot
        if not mine.any():
            return None
        rows = np.flatnonzero(mine)
        k = int(rows[np.argmin(data.contact.dist[rows])])  # deepest penetration first
        robot_geom, other = (g[k, 0], g[k, 1]) if pa[k] > 0 else (g[k, 1], g[k, 0])
        code = int(self.part[robot_geom])
        if code in (_PAD, _FINGER):
            tcp = data.site_xpos[self.tcp_site]
            approach = data.site_xmat[self.tcp_site].reshape(3, 3)[:, 2]
            along = float(np.dot(data.contact.pos[k] - tcp, approach))
            if along > robot.FINGERTIP_OFFSET - robot.TCP_OFFSET - FINGERTIP_BAND:
                code = _FINGERTIP
        obj = int(self.geom_object[other])
        return Hit(part=_PARTS[code], thing=_THINGS[int(self.thing[other])], object=obj)
