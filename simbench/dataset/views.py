"""Rendering dataset views: free camera poses around the workspace of a settled scene.

The scene's physics model keeps the robot (the layout is settled exactly as a benchmark
trial, :func:`simbench.world.trial.start_trial`); views are rendered from a *render model*:
a copy of the scene's spec without the robot (``link0`` and everything below it deleted) and
with one world camera ``dataset_view`` of the wrist camera's field of view (fovy 42.6°), so
the arm never occludes the table — as in GraspNet-1Billion, whose camera was on the arm.
Object states are copied over by body name.

Camera poses (:func:`sample_view_poses`) lie on a spherical cap over the workspace centre:
distance 0.35–0.60 m, elevation 45–90°, azimuth stratified over the views (one per 360°/V
sector, jittered), looking at the centre jittered by ±3 cm, with a random roll about the
optical axis; a pure function of the seed.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from simbench.sensing.camera import MJ_TO_CV, RGBDCamera, RGBDFrame
from simbench.world.scene import SceneModel

__all__ = ["VIEW_CAMERA", "ViewRenderer", "look_at", "sample_view_poses"]

FloatArray = NDArray[np.float64]
VIEW_CAMERA = "dataset_view"
WRIST_FOVY_DEG = 42.6


def look_at(eye: FloatArray, target: FloatArray, roll: float = 0.0) -> FloatArray:
    """world_T_cam (OpenCV axes: z forward to ``target``), rolled by ``roll`` about z."""
    z = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.999 else np.array([1.0, 0.0, 0.0])
    x = np.cross(z, up)          # image right
    x /= np.linalg.norm(x)
    y = np.cross(z, x)           # image down
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], 1)
    T[:3, 3] = eye
    return T


def sample_view_poses(n: int, rng: np.random.Generator, centre: FloatArray,
                      distance: tuple[float, float] = (0.35, 0.60),
                      elevation_deg: tuple[float, float] = (45.0, 90.0),
                      target_jitter: float = 0.03) -> FloatArray:
    """(n, 4, 4) camera poses on the cap over ``centre`` (see the module doc)."""
    out = np.zeros((n, 4, 4))
    c = np.asarray(centre, dtype=np.float64)
    for k in range(n):
        az = 2 * np.pi * (k + rng.random()) / max(n, 1)
        # Uniform on the cap's area: sin(elevation) uniform.
        s_lo, s_hi = np.sin(np.deg2rad(elevation_deg[0])), np.sin(np.deg2rad(elevation_deg[1]))
        el = np.arcsin(rng.uniform(s_lo, s_hi))
        r = rng.uniform(*distance)
        target = c + np.array([*rng.uniform(-target_jitter, target_jitter, 2), 0.0])
        eye = target + r * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        out[k] = look_at(eye, target, roll=rng.uniform(-np.pi, np.pi))
    return out


def _quat_from_matrix(R: FloatArray) -> FloatArray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


@dataclass
class ViewRenderer:
    """Renders RGB-D frames of a scene's objects from arbitrary camera poses."""

    model: mujoco.MjModel
    data: mujoco.MjData
    camera: RGBDCamera
    cam_id: int
    geom_object: NDArray[np.int32]
    qpos_adr: NDArray[np.int64]     # per scene object: free-joint qpos address (render model)

    @classmethod
    def build(cls, scene: SceneModel, width: int, height: int) -> ViewRenderer:
        spec = scene.spec.copy()
        spec.delete(spec.body("link0"))
        spec.worldbody.add_camera(name=VIEW_CAMERA, fovy=WRIST_FOVY_DEG, pos=[0.5, 0.0, 0.5])
        g = spec.visual.global_
        g.offwidth, g.offheight = max(g.offwidth, width), max(g.offheight, height)
        model = spec.compile()
        n = len(scene.info.objects)
        geom_object = np.full(model.ngeom, -1, dtype=np.int32)
        adr = np.zeros(n, dtype=np.int64)
        for i in range(n):
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"obj{i}")
            geom_object[model.geom_bodyid == bid] = i
            adr[i] = model.jnt_qposadr[model.body_jntadr[bid]]
        camera = RGBDCamera(model, geom_object, camera=VIEW_CAMERA, width=width, height=height)
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, VIEW_CAMERA)
        return cls(model, mujoco.MjData(model), camera, int(cam_id), geom_object, adr)

    def set_objects(self, scene: SceneModel, data: mujoco.MjData) -> None:
        """Copy the objects' poses from the scene's physics state."""
        for i, src in enumerate(scene.info.qpos_adr):
            self.data.qpos[self.qpos_adr[i]:self.qpos_adr[i] + 7] = data.qpos[src:src + 7]
        mujoco.mj_kinematics(self.model, self.data)

    def render(self, world_T_cam: FloatArray) -> RGBDFrame:
        """The clean frame seen from ``world_T_cam`` (OpenCV axes)."""
        T = np.asarray(world_T_cam, dtype=np.float64)
        self.model.cam_pos[self.cam_id] = T[:3, 3]
        self.model.cam_quat[self.cam_id] = _quat_from_matrix(T[:3, :3] @ MJ_TO_CV)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        return self.camera.render(self.data)

    def close(self) -> None:
        self.camera.close()
