"""Wrist RGB-D rendering from a MuJoCo camera: intrinsics, OpenCV pose, four render passes.

Projection (verified in tests/sensing/test_sensing.py against rendered images). MuJoCo renders a
camera with an OpenGL frustum whose near-plane window is ``[left, right] × [bottom, top]``
at distance ``near``. A pixel spans one unit and OpenCV puts pixel centres at integer
coordinates, so a camera-frame point ``(x, y, z)`` (OpenCV: x right, y down, z forward)
lands at

    u = fx x / z + cx,   fx = near · W / (right − left),   cx = −left · W / (right − left) − ½
    v = fy y / z + cy,   fy = near · H / (top − bottom),   cy = top · H / (top − bottom) − ½

For an ordinary camera (``fovy``, no sensor intrinsics) the frustum is symmetric with square
pixels: ``fy = fx = H / (2 tan(fovy / 2))``, ``cx = (W − 1) / 2``, ``cy = (H − 1) / 2``.

Transparent geoms: MuJoCo's colour pass draws geoms with alpha < 1 after the opaque ones
without writing the depth buffer, so depth read from it is the surface *behind* the glass.
The depth and segmentation passes of ``mujoco.Renderer`` turn on segmentation rendering
(``mjRND_SEGMENT``), which draws every geom opaque with its id colour and writes depth, so
``Renderer``'s depth is the first-surface depth including glass. We use that for
``depth`` and hide geom group 2 (transparent visuals, docs/ARCHITECTURE.md) for
``depth_background``. Depth and segmentation come from that one pass: its depth buffer is
read through ``Renderer``'s depth conversion and its colour buffer holds each geom's id colour
``segid + 1 = r + 256 g + 65536 b`` (0: nothing drawn).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import TracebackType

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["MJ_TO_CV", "Intrinsics", "RGBDCamera", "RGBDFrame", "camera_pose_opencv"]

# MuJoCo camera axes: x right, y up, looking along −z. OpenCV: x right, y down, z forward.
MJ_TO_CV: NDArray[np.float64] = np.diag([1.0, -1.0, -1.0])

# Geom groups (docs/ARCHITECTURE.md): 0 static scene, 1 robot + opaque objects,
# 2 transparent object visuals, 3 collision only (never rendered).
_VISIBLE_GROUPS = (0, 1, 2)
_BACKGROUND_GROUPS = (0, 1)
_TRANSPARENT_GROUP = 2


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, pixel centres at integer coordinates (OpenCV)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> NDArray[np.float64]:
        """``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_fovy(cls, fovy_rad: float, width: int, height: int) -> Intrinsics:
        """MuJoCo camera with vertical field of view ``fovy``: square pixels, centred axis."""
        fy = height / (2.0 * np.tan(fovy_rad / 2.0))
        return cls(width, height, float(fy), float(fy), (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def from_frustum(cls, left: float, right: float, bottom: float, top: float, near: float,
                     width: int, height: int) -> Intrinsics:
        """From an OpenGL frustum's near-plane window (see the module docstring)."""
        sx, sy = width / (right - left), height / (top - bottom)
        return cls(width, height, float(near * sx), float(near * sy),
                   float(-left * sx - 0.5), float(top * sy - 0.5))

    def project(self, pts_cam: NDArray[np.floating]) -> NDArray[np.float64]:
        """(..., 2) pixel coordinates ``(u, v)`` of camera-frame points (..., 3), z > 0."""
        p = np.asarray(pts_cam, dtype=np.float64)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], -1)


def camera_pose_opencv(model: mujoco.MjModel, data: mujoco.MjData, cam_id: int) -> NDArray[np.float64]:
    """4×4 world_T_cam with OpenCV axes: ``R_cv = R_mj · diag(1, −1, −1)``, t = camera position.

    Reads ``data.cam_xpos`` / ``data.cam_xmat``, so kinematics must be current
    (``mj_forward`` or ``mj_kinematics`` + ``mj_camlight``).
    """
    if not 0 <= cam_id < model.ncam:
        raise ValueError(f"camera id {cam_id} out of range [0, {model.ncam})")
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cam_id].reshape(3, 3) @ MJ_TO_CV
    T[:3, 3] = data.cam_xpos[cam_id]
    return T


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One clean (noise-free) wrist RGB-D frame.

    - ``rgb``: (H, W, 3) uint8, geom groups 0–2;
    - ``depth``: (H, W) float32 metres, z-depth along the optical axis (not ray length),
      first surface including transparent geoms, 0 where nothing is hit;
    - ``depth_background``: same with the transparent visuals (group 2) hidden;
    - ``segmentation``: (H, W) int32 object index (``geom_object`` of the geom), −1 elsewhere;
    - ``intrinsics``; ``world_T_cam``: 4×4, OpenCV camera axes.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    depth_background: NDArray[np.float32]
    segmentation: NDArray[np.int32]
    intrinsics: Intrinsics
    world_T_cam: NDArray[np.float64]

    @property
    def K(self) -> NDArray[np.float64]:
        return self.intrinsics.K

    @property
    def cam_T_world(self) -> NDArray[np.float64]:
        """Rigid inverse of ``world_T_cam``."""
        R, t = self.world_T_cam[:3, :3], self.world_T_cam[:3, 3]
        inv = np.eye(4)
        inv[:3, :3] = R.T
        inv[:3, 3] = -R.T @ t
        return inv


def _option(groups: Sequence[int]) -> mujoco.MjvOption:
    """Visualisation options showing exactly ``groups`` of geoms and no sites/decor."""
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 0
    for g in groups:
        opt.geomgroup[g] = 1
    opt.sitegroup[:] = 0  # sites (tcp, flange markers) are not physical surfaces
    return opt


class RGBDCamera:
    """Renders :class:`RGBDFrame` s from one model camera with one reused ``mujoco.Renderer``.

    ``geom_object``: (ngeom,) int, object index of each geom or −1 (``SceneInfo.geom_object``).
    ``object_kinds`` is optional and only kept for callers (``self.object_kinds``).
    ``shadows`` toggles shadow mapping in the colour pass (depth and segmentation never use it).
    Passes per frame: colour and depth + segmentation (one scene update, groups 0–2) and
    background depth (groups 0–1; skipped and copied from ``depth`` when the model has no
    group-2 geoms). Use as a context manager or call :meth:`close`.
    """

    def __init__(self, model: mujoco.MjModel, geom_object: NDArray[np.integer], *,
                 object_kinds: Sequence[str] | None = None, camera: str | int = "wrist",
                 width: int = 640, height: int = 480, shadows: bool = True) -> None:
        geom_object = np.asarray(geom_object)
        if geom_object.shape != (model.ngeom,):
            raise ValueError(f"geom_object must have shape ({model.ngeom},), got {geom_object.shape}")
        cam_id = camera if isinstance(camera, int) else mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if not 0 <= cam_id < model.ncam:
            raise ValueError(f"camera {camera!r} not found in the model ({model.ncam} cameras)")
        self.model = model
        self.cam_id = int(cam_id)
        self.object_kinds = tuple(object_kinds) if object_kinds is not None else None
        # Lookup geom id -> object index, with a trailing -1 for "not a geom".
        self._geom_object = np.append(geom_object.astype(np.int32), np.int32(-1))
        self._has_transparent = bool(np.any(model.geom_group == _TRANSPARENT_GROUP))
        self._opt_all = _option(_VISIBLE_GROUPS)
        self._opt_bg = _option(_BACKGROUND_GROUPS)
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except mujoco.FatalError as exc:  # typically no GL backend: mujoco imported first
            raise RuntimeError(f"cannot create an OpenGL context ({exc}); import simbench before "
                               "mujoco or set MUJOCO_GL=egl in the environment") from exc
        self._far = float(model.vis.map.zfar * model.stat.extent)
        # Shadow maps dominate the colour pass on software GL (~150 ms of ~200 ms per frame with
        # two 4096² shadow maps on llvmpipe); shadows=False trades them for speed.
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
        # The frustum depends on the model only; read it once from a scene update.
        self._renderer.update_scene(mujoco.MjData(model), self.cam_id, self._opt_all)
        if self._renderer.scene.camera[0].orthographic:
            self._renderer.close()
            raise ValueError(f"camera {camera!r} is orthographic; a pinhole camera is required")
        self.intrinsics = self._frustum_intrinsics()

    @property
    def width(self) -> int:
        return self.intrinsics.width

    @property
    def height(self) -> int:
        return self.intrinsics.height

    def _frustum_intrinsics(self) -> Intrinsics:
        cam = self._renderer.scene.camera[0]
        w, h = self._renderer.width, self._renderer.height
        half_w = cam.frustum_width
        if half_w <= 0:  # MuJoCo derives the width from the viewport aspect ratio
            half_w = 0.5 * (w / h) * (cam.frustum_top - cam.frustum_bottom)
        return Intrinsics.from_frustum(cam.frustum_center - half_w, cam.frustum_center + half_w,
                                       cam.frustum_bottom, cam.frustum_top, cam.frustum_near, w, h)

    def _depth(self) -> NDArray[np.float32]:
        r = self._renderer
        r.enable_depth_rendering()
        depth = r.render()
        r.disable_depth_rendering()
        depth[~(depth < 0.99 * self._far)] = 0.0  # background (far plane) -> invalid
        return depth

    def _segmentation(self) -> NDArray[np.int32]:
        """Object index per pixel from the id colours left in the buffer by :meth:`_depth`.

        ``Renderer``'s depth pass draws with ``mjRND_SEGMENT | mjRND_IDCOLOR``, the same flags
        as its segmentation pass, so its colour buffer is the segmentation image: reading it
        saves a second draw of the scene.
        """
        r = self._renderer
        rgb = np.empty((r.height, r.width, 3), dtype=np.uint8)
        # Renderer keeps its viewport and GL context in private attributes;
        # tests/sensing/test_sensing.py checks this read against Renderer's own segmentation
        # pass, so a mujoco release that renames them fails that test.
        mujoco.mjr_readPixels(rgb, None, r._rect, r._mjr_context)
        rgb = rgb[::-1]  # OpenGL rows run bottom-up; Renderer flips its images the same way
        segid = (rgb[..., 0].astype(np.int32) | (rgb[..., 1].astype(np.int32) << 8)
                 | (rgb[..., 2].astype(np.int32) << 16))
        scene = r.scene
        lut = np.full(scene.ngeom + 1, -1, dtype=np.int32)  # id colour -> object index
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for g in scene.geoms[: scene.ngeom]:
            if g.segid >= 0 and g.objtype == geom_type:
                lut[g.segid + 1] = self._geom_object[g.objid]
        return lut[segid]

    def render(self, data: mujoco.MjData) -> RGBDFrame:
        """Render the clean frame for the current ``data`` (kinematics must be current)."""
        r = self._renderer
        r.update_scene(data, self.cam_id, self._opt_all)
        rgb = r.render()
        depth = self._depth()
        seg = self._segmentation()
        if self._has_transparent:
            r.update_scene(data, self.cam_id, self._opt_bg)
            background = self._depth()
        else:
            background = depth.copy()
        return RGBDFrame(rgb=rgb, depth=depth, depth_background=background, segmentation=seg,
                         intrinsics=self.intrinsics,
                         world_T_cam=camera_pose_opencv(self.model, data, self.cam_id))

    def close(self) -> None:
        """Free the renderer's GL resources (idempotent)."""
        self._renderer.close()

    def __enter__(self) -> RGBDCamera:  # noqa: PYI034
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
