"""2F-85 gripper commands and observations: opening, close-until-stall, what is in the hand.

The model's gripper (``simbench/assets/robot/panda_2f85.xml``) is a position servo on the ``opening``
tendon (q_left + q_right = pad separation) with a 100 N force limit; the finger drive's
damping makes its free speed 0.1 m/s. Closing ramps the command down at the 2F-85's speed
until the pads stall on something, then commands 0 so the servo squeezes at its force limit,
as the real gripper holds an object. Everything here only reads contacts and joint state:
objects move by physics alone.

Grip friction follows the object: :meth:`Gripper.update_pad_friction` gives each pad the
pad-object coefficient of the object it touches (``materials.PAD_FRICTION``; the pads have
contact priority, so MuJoCo uses the pad's value in every pad contact) and the model's value
when it touches no object. It is called once per control period, so a new contact's first
period (20 ms, while the pads are still closing) uses the previous value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from simbench.world import robot

_CORNERS = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)


@dataclass(frozen=True)
class CloseConfig:
    """Closing: the opening command ramps down at 0.1 m/s (2F-85: 20-150 mm/s, Robotiq spec;
    also the model's free finger speed). Stalled = pads slower than 5 mm/s for 60 ms while the
    command is > 2 mm ahead of them (the servo is pushing: ≥ 20 N at kp 10⁴ N/m)."""

    speed: float = 0.10
    stall_speed: float = 0.005
    stall_time: float = 0.06
    max_time: float = 1.2


class Gripper:
    """Gripper helpers bound to one compiled model (robot ids, object map)."""

    def __init__(self, model: mujoco.MjModel, ids: robot.RobotIds, geom_object: np.ndarray) -> None:
        self.model = model
        self.ids = ids
        self.geom_object = np.asarray(geom_object)
        # Finger side of every geom: 0 left finger body (pad + link), 1 right, -1 elsewhere.
        self._side = np.full(model.ngeom, -1, dtype=np.int8)
        for side, joint in enumerate(ids.finger_joints):
            self._side[model.geom_bodyid == model.jnt_bodyid[joint]] = side
        self._pads = np.asarray(ids.pad_geoms)
        self._pad_default = model.geom_friction[self._pads, 0].copy()
        self._pad_by_object: np.ndarray | None = None

    def set_object_pad_friction(self, per_object: np.ndarray | None) -> None:
        """Pad-object sliding friction per object index (None: the model's pad value always)."""
        self._pad_by_object = None if per_object is None else np.asarray(per_object, dtype=float)
        self.reset_pad_friction()

    def reset_pad_friction(self) -> None:
        """Back to the model's pad friction (each attempt starts from it: determinism)."""
        self.model.geom_friction[self._pads, 0] = self._pad_default

    def update_pad_friction(self, data: mujoco.MjData) -> None:
        """Each pad gets the lowest pad-object friction of the objects it touches now."""
        if self._pad_by_object is None:
            return
        n = data.ncon
        g = data.contact.geom[:n] if n else np.zeros((0, 2), dtype=np.int32)
        for k, pad in enumerate(self._pads):
            other = np.concatenate([g[g[:, 0] == pad, 1], g[g[:, 1] == pad, 0]])
            objs = self.geom_object[other]
            objs = objs[objs >= 0]
            mu = float(self._pad_by_object[objs].min()) if len(objs) else float(self._pad_default[k])
            self.model.geom_friction[pad, 0] = mu

    def opening(self, data: mujoco.MjData) -> float:
        """Pad separation (m): the ``opening`` tendon length (= q_left + q_right)."""
        return float(data.ten_length[self.ids.gripper_tendon])

    def command(self, data: mujoco.MjData, opening: float) -> None:
        data.ctrl[self.ids.gripper_actuator] = float(np.clip(opening, 0.0, robot.GRIPPER_MAX_OPENING))

    def close_until_stall(self, data: mujoco.MjData, step: Callable[[], None], dt: float,
                          cfg: CloseConfig) -> float:
        """Ramp the command down until the pads stall; ``step`` advances physics by ``dt``.

        Returns the opening when closing stopped (≈ the object's width, or ~0 on nothing).
        """
        act = self.ids.gripper_actuator
        cmd = min(float(data.ctrl[act]), self.opening(data))
        still, t, last = 0.0, 0.0, self.opening(data)
        while t < cfg.max_time:
            cmd = max(0.0, cmd - cfg.speed * dt)
            data.ctrl[act] = cmd
            step()
            t += dt
            now = self.opening(data)
            speed = abs(now - last) / dt
            last = now
            still = still + dt if (speed < cfg.stall_speed and cmd < now - 0.002) else 0.0
            if still >= cfg.stall_time or (cmd == 0.0 and now < 0.002):
                break
        data.ctrl[act] = 0.0  # keep squeezing at the force limit, as the real gripper does
        return last

    def _touching(self, data: mujoco.MjData) -> list[set[int]]:
        """Objects in contact with the left and the right finger (pads or finger links)."""
        touching: list[set[int]] = [set(), set()]
        n = data.ncon
        if n == 0:
            return touching
        g = data.contact.geom[:n]
        for a, b in ((g[:, 0], g[:, 1]), (g[:, 1], g[:, 0])):
            side, obj = self._side[a], self.geom_object[b]
            for s in (0, 1):
                touching[s].update(int(o) for o in obj[(side == s) & (obj >= 0)])
        return touching

    def objects_in_hand(self, data: mujoco.MjData) -> tuple[int, ...]:
        """Objects touching both fingers right now."""
        left, right = self._touching(data)
        return tuple(sorted(left & right))

    def objects_on_fingers(self, data: mujoco.MjData) -> tuple[int, ...]:
        """Objects touching either finger (e.g. still hanging on one after opening)."""
        left, right = self._touching(data)
        return tuple(sorted(left | right))

    def held_extent(self, data: mujoco.MjData, objects: tuple[int, ...]) -> tuple[np.ndarray, float]:
        """(xy centre, lowest z) of the objects' collision geoms, from their world AABB corners."""
        pts = []
        for gid in np.flatnonzero(np.isin(self.geom_object, objects)):
            local = self.model.geom_aabb[gid, :3] + _CORNERS * self.model.geom_aabb[gid, 3:]
            pts.append(data.geom_xpos[gid] + local @ data.geom_xmat[gid].reshape(3, 3).T)
        p = np.concatenate(pts)
        return 0.5 * (p[:, :2].min(axis=0) + p[:, :2].max(axis=0)), float(p[:, 2].min())
