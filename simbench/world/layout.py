"""Clutter layout: drop a scene's objects above the workspace and let physics settle them.

A trial's layout is a pure function of (suite, track, scene, trial, seed): the caller passes
a Generator seeded from those. Objects are dropped in random order at random positions and
orientations (``workspace.upright_fraction`` upright with a random yaw — 60 % by default —
the rest uniformly random, so cups and bottles also lie on their sides), each released just above whatever it overlaps so that nothing starts
interpenetrating. Physics runs until every object is at rest; objects that come to rest
outside the workspace (rolled off, bounced out) or wedged more than 2 mm into another object
(a glass fallen into a glass) are dropped again.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simbench.world import robot
from simbench.world.scene import SceneModel
from simbench.world.suite import WorkspaceConfig

SETTLE_CHUNK_S = 0.05  # check rest every 50 ms of simulated time
MIN_SETTLE_S = 0.3  # objects must be watched long enough to be sure they stopped
MAX_PENETRATION = 0.002  # m: deeper object contacts at rest make the upper object drop again
DROP_CANDIDATES = 48  # random drop points tried per object; the least-piled one is used


@dataclass(frozen=True)
class LayoutResult:
    """What settling achieved (for tests and the world benchmark)."""

    sim_time: float  # simulated seconds until everything was at rest
    redrops: int  # objects dropped again because they settled outside the workspace
    max_speed: float  # fastest object point speed at the end (m/s)
    max_penetration: float  # deepest object contact penetration at the end (m, >= 0)
    outside: tuple[int, ...]  # objects still outside the workspace (or wedged) after all re-drops


def reset_robot(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Arm at the observation pose, holding it, gripper open."""
    ids = robot.RobotIds.from_model(model)
    data.qpos[ids.arm_qpos_adr] = robot.HOME_QPOS
    data.qvel[ids.arm_dof_adr] = 0.0
    data.ctrl[ids.arm_actuators] = robot.HOME_QPOS
    data.ctrl[ids.gripper_actuator] = robot.GRIPPER_MAX_OPENING
    robot.set_finger_qpos(model, data, robot.GRIPPER_MAX_OPENING)


def _random_quat(rng: np.random.Generator, upright_fraction: float, upright: bool = False) -> np.ndarray:
    if upright or rng.random() < upright_fraction:
        yaw = rng.uniform(-np.pi, np.pi)
        return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _rotated_extent(vertices: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """Rotated vertices' xy-box centre offset, z min, z max and xy footprint radius."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    v = vertices @ rot.reshape(3, 3).T
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo[:2] + hi[:2]) / 2
    radius = float(np.max(np.linalg.norm(v[:, :2] - centre, axis=1)))
    return centre, float(lo[2]), float(hi[2]), radius


def drop_object(scene: SceneModel, data: mujoco.MjData, index: int, rng: np.random.Generator,
                workspace: WorkspaceConfig, placed: list[tuple[np.ndarray, float, float]],
                upright: bool = False) -> None:
    """Pose object ``index`` above a random workspace point, clear of ``placed`` footprints.

    ``upright`` forces a standing pose (random yaw), used for re-drops. ``placed`` holds (xy centre, footprint radius, top z) of objects already dropped. Of
    ``DROP_CANDIDATES`` random points the one with the lowest pile under it is used (the
    scene stays cluttered but no tower builds up), and the object's lowest point is released
    a little above the highest footprint it overlaps, so nothing starts interpenetrating.
    """
    info = scene.info
    verts = scene.assets[index].visual.vertices
    quat = _random_quat(rng, workspace.upright_fraction, upright)
    centre_off, zmin, zmax, radius = _rotated_extent(verts, quat)
    half = np.maximum(np.asarray(workspace.size) / 2 - radius, 0.02)
    best: tuple[float, np.ndarray] | None = None
    for xy in np.asarray(workspace.center) + rng.uniform(-half, half, size=(DROP_CANDIDATES, 2)):
        floor = info.table_height
        for pxy, prad, ptop in placed:
            if np.linalg.norm(pxy - xy) < prad + radius:
                floor = max(floor, ptop)
        if best is None or floor < best[0] - 1e-9:
            best = (floor, xy)
    floor, xy = best
    z = floor + workspace.drop_height * rng.uniform(0.2, 1.0) - zmin
    adr, dof = info.qpos_adr[index], info.dof_adr[index]
    data.qpos[adr:adr + 3] = [xy[0] - centre_off[0], xy[1] - centre_off[1], z]
    data.qpos[adr + 3:adr + 7] = quat
    data.qvel[dof:dof + 6] = 0.0
    placed.append((xy, radius, z + zmax))


def object_speeds(scene: SceneModel, data: mujoco.MjData) -> np.ndarray:
    """Upper bound of each object's point speed: |v| + |w| * radius (m/s)."""
    info = scene.info
    speeds = np.empty(len(info.objects))
    for i, dof in enumerate(info.dof_adr):
        v = data.qvel[dof:dof + 3]
        w = data.qvel[dof + 3:dof + 6]
        speeds[i] = np.linalg.norm(v) + np.linalg.norm(w) * max(info.objects[i].radius, 0.02)
    return speeds


def object_positions(scene: SceneModel, data: mujoco.MjData) -> np.ndarray:
    """World positions of the object body origins, (N, 3)."""
    return data.xpos[scene.info.body_ids].copy()


def wedged_objects(scene: SceneModel, data: mujoco.MjData, tolerance: float = MAX_PENETRATION) -> np.ndarray:
    """Objects penetrating another object (or the table) deeper than ``tolerance``.

    Of two interpenetrating objects the upper one is returned: it is the one that fell into
    the other (typically a glass dropped into a glass) and the one to drop again.
    """
    g2o = scene.info.geom_object
    z = data.xpos[scene.info.body_ids][:, 2]
    bad = np.zeros(len(scene.info.objects), dtype=bool)
    for c in data.contact[: data.ncon]:
        if c.dist >= -tolerance:
            continue
        a, b = int(g2o[c.geom1]), int(g2o[c.geom2])
        if a >= 0 and b >= 0:
            bad[a if z[a] >= z[b] else b] = True
        elif a >= 0 or b >= 0:
            bad[max(a, b)] = True
    return bad


def max_penetration(scene: SceneModel, data: mujoco.MjData) -> float:
    """Deepest penetration among contacts that involve an object (m, >= 0)."""
    g2o = scene.info.geom_object
    deepest = 0.0
    for c in data.contact[: data.ncon]:
        if g2o[c.geom1] >= 0 or g2o[c.geom2] >= 0:
            deepest = max(deepest, -float(c.dist))
    return deepest


def settle(scene: SceneModel, data: mujoco.MjData, workspace: WorkspaceConfig,
           rng: np.random.Generator) -> LayoutResult:
    """Drop every object and simulate until all rest inside the workspace.

    Resets ``data`` first. Objects that settle outside the workspace are dropped again (up to
    ``workspace.max_redrops`` rounds); the returned result says how long it took.
    """
    model = scene.model
    mujoco.mj_resetData(model, data)
    reset_robot(model, data)
    n = len(scene.info.objects)
    placed: list[tuple[np.ndarray, float, float]] = []
    for i in rng.permutation(n):
        drop_object(scene, data, int(i), rng, workspace, placed)
    mujoco.mj_forward(model, data)

    chunk = max(1, int(round(SETTLE_CHUNK_S / model.opt.timestep)))
    sim_time, redrops, watched = 0.0, 0, 0.0
    limit = workspace.settle_time * (1 + workspace.max_redrops)
    outside: np.ndarray = np.zeros(n, dtype=bool)
    while sim_time < limit:
        mujoco.mj_step(model, data, nstep=chunk)
        sim_time += chunk * model.opt.timestep
        watched += chunk * model.opt.timestep
        pos = object_positions(scene, data)
        outside = ~workspace.contains(pos[:, :2]) | (pos[:, 2] < scene.info.table_height - 0.02)
        resting = not np.any(object_speeds(scene, data) > workspace.rest_speed)
        if resting and watched >= MIN_SETTLE_S:
            outside |= wedged_objects(scene, data)
            if not outside.any():
                break
        # Strays are dropped again at once (no need to wait for a rolling can to stop), on
        # top of the others; after max_redrops rounds per object we give up and report them.
        if not outside.any() or redrops >= workspace.max_redrops * n:
            continue
        placed = [(pos[j, :2], scene.info.objects[j].radius, _top(scene, data, j)) for j in range(n)
                  if not outside[j]]
        for j in np.flatnonzero(outside):
            # Upright this time: a tall bottle dropped on its side is what rolled away.
            drop_object(scene, data, int(j), rng, workspace, placed, upright=True)
            redrops += 1
        mujoco.mj_forward(model, data)
        watched = 0.0
    return LayoutResult(
        sim_time=sim_time, redrops=redrops, max_speed=float(object_speeds(scene, data).max(initial=0.0)),
        max_penetration=max_penetration(scene, data), outside=tuple(int(j) for j in np.flatnonzero(outside)),
    )


def _top(scene: SceneModel, data: mujoco.MjData, index: int) -> float:
    """Highest point of object ``index``'s visual mesh in the world (m)."""
    verts = scene.assets[index].visual.vertices
    rot = data.xmat[scene.info.body_ids[index]].reshape(3, 3)
    return float((verts @ rot.T)[:, 2].max() + data.xpos[scene.info.body_ids[index]][2])
