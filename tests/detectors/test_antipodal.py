"""Antipodal detector and gripper collision model on synthetic, simulator-free observations.

The depth image is rendered here by exact ray–plane intersection per triangle (a tiny
z-buffer rasteriser): a virtual camera 0.5 m above the table looks straight down
(camera z = world −z, OpenCV axes), K with fx = fy = 615 at 640 × 480.
"""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from simbench.api import get_detector
from simbench.api.detector import Observation
from simbench.api.grasps import grasp_to_tcp
from simbench.detectors.antipodal import AntipodalDetector
from simbench.geometry.gripper import (
    DEFAULT_GEOMETRY,
    closing_extent,
    collision_free,
    enclosing_widths,
    gripper_boxes,
    points_between_fingers,
)
from simbench.geometry.pointcloud import estimate_table_height

H, W = 480, 640
K = np.array([[615.0, 0.0, (W - 1) / 2], [0.0, 615.0, (H - 1) / 2], [0.0, 0.0, 1.0]])


def camera_pose(height: float = 0.5) -> np.ndarray:
    """world_T_cam for a camera ``height`` above the origin looking down (OpenCV axes)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # x right = world x, y down = world −y, z = −z
    T[:3, 3] = [0.0, 0.0, height]
    return T


def pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


def render_depth(meshes: list[trimesh.Trimesh], world_T_cam: np.ndarray,
                 table_z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Clean z-depth (H, W) float32 and object index per pixel (−1 = table)."""
    cam_T_world = np.linalg.inv(world_T_cam)
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    # Table plane z_w = table_z: in the camera frame n·X = c with n = R^T e_z.
    n = world_T_cam[:3, :3].T @ np.array([0, 0, 1.0])
    c = table_z - world_T_cam[2, 3]
    depth = np.where(rays @ n < 0, c / (rays @ n), np.inf)
    seg = np.full((H, W), -1, np.int32)
    for idx, m in enumerate(meshes):
        tri = (m.vertices @ cam_T_world[:3, :3].T + cam_T_world[:3, 3])[m.faces]   # (F, 3, 3)
        for a, b, cc in tri:
            pts = np.array([a, b, cc])
            uv = pts[:, :2] / pts[:, 2:] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
            u0, v0 = np.maximum(np.floor(uv.min(0)).astype(int), 0)
            u1, v1 = np.minimum(np.ceil(uv.max(0)).astype(int), [W - 1, H - 1])
            if u1 < u0 or v1 < v0:
                continue
            r = rays[v0:v1 + 1, u0:u1 + 1]
            # Möller–Trumbore along each pixel ray from the camera centre.
            e1, e2 = b - a, cc - a
            p = np.cross(r, e2)
            det = p @ e1
            if np.all(np.abs(det) < 1e-15):
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / det
                s = -a
                bu = (p @ s) * inv
                q = np.cross(s, e1)
                bv = (r * q).sum(-1) * inv
                t = (q @ e2) * inv
            hit = (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 0)
            z = np.where(hit, t, np.inf)  # rays have z = 1, so t is the z-depth
            block = depth[v0:v1 + 1, u0:u1 + 1]
            closer = z < block
            block[closer] = z[closer]
            seg[v0:v1 + 1, u0:u1 + 1][closer] = idx
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32), seg


def placed(mesh: trimesh.Trimesh, T: np.ndarray) -> trimesh.Trimesh:
    m = mesh.copy()
    m.apply_transform(T)
    return m


BOX = trimesh.creation.box(extents=(0.06, 0.06, 0.08))   # centred: lift by 0.04
CYL = trimesh.creation.cylinder(radius=0.03, height=0.10, sections=48)
CUP = trimesh.creation.revolve(np.array([[0, 0], [0.035, 0], [0.04, 0.09], [0.036, 0.09],
                                         [0.031, 0.006], [0, 0.006]]), sections=40)


def scene_obs(meshes: list[trimesh.Trimesh]) -> tuple[Observation, np.ndarray]:
    T = camera_pose()
    depth, seg = render_depth(meshes, T)
    return Observation(rgb=np.zeros((H, W, 3), np.uint8), depth=depth, K=K, world_T_cam=T), seg


@pytest.fixture(scope="module")
def three_objects() -> tuple[Observation, np.ndarray, list[np.ndarray]]:
    poses = [pose(0.0, 0.0, 0.04, 0.3), pose(0.12, 0.05, 0.05), pose(-0.12, -0.04, 0.0)]
    meshes = [placed(BOX, poses[0]), placed(CYL, poses[1]), placed(CUP, poses[2])]
    obs, seg = scene_obs(meshes)
    return obs, seg, poses


# --------------------------------------------------------------------------- gripper model
def _topdown(x: float, y: float, z_t: float, yaw: float = 0.0) -> np.ndarray:
    """Grasp pose: approach −z, closing (cos yaw, sin yaw, 0), centre at (x, y, z_t)."""
    a = np.array([0, 0, -1.0])
    c = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    T = np.eye(4)
    T[:3, :3] = np.stack([a, c, np.cross(a, c)], 1)
    T[:3, 3] = [x, y, z_t]
    return T


def test_collision_free_finger_palm_and_table() -> None:
    T = _topdown(0.0, 0.0, 0.10)   # closing along world x; fingertips at z = 0.10 − 0.04
    w, d = 0.04, 0.04
    o = w + 0.02                   # pre-shaped opening
    tip_z = 0.10 - d
    inside_finger = np.array([[o / 2 + 0.01, 0.0, tip_z + 0.01]])   # in the +y_g finger box
    between = np.array([[0.0, 0.0, tip_z + 0.01]])                  # closing region: free
    beside = np.array([[o / 2 + 0.01, 0.03, tip_z + 0.01]])         # past the finger in z_g
    palm = np.array([[0.04, 0.0, tip_z + 0.065 + 0.03]])
    swept = np.array([[o / 2 + 0.01, 0.0, tip_z + 0.065 + 0.09]])   # behind the palm
    one = lambda p, **kw: bool(collision_free(p, T[None], [w], [d], 0.0, **kw)[0])
    assert not one(inside_finger)
    assert one(between) and one(beside)
    assert not one(palm)
    assert not one(swept, sweep=0.10) and one(swept, sweep=0.0)
    pts = np.vstack([between, inside_finger, beside])
    assert points_between_fingers(pts, T[None], [w], [d])[0] == 1
    # Table: fingertips 2 mm above it (< the 3 mm margin) collide, 1 cm above is free.
    low, high = _topdown(0.0, 0.0, 0.042), _topdown(0.0, 0.0, 0.05)
    got = collision_free(np.zeros((0, 3)), np.stack([low, high]), [w, w], [d, d], 0.0)
    assert got.tolist() == [False, True]
    # A finger box corner tilted below the table collides even with the tip centre above.
    tilted = _topdown(0.0, 0.0, 0.06)
    c, s_ = np.cos(0.5), np.sin(0.5)
    tilted[:3, :3] = np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]]) @ tilted[:3, :3]
    assert not collision_free(np.zeros((0, 3)), tilted[None], [0.08], [d], 0.0)[0]


def test_collision_free_batched_matches_bruteforce() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 0.25], (3000, 3))
    n = 400
    T = np.stack([_topdown(*rng.uniform(-0.05, 0.05, 2), rng.uniform(0.05, 0.15),
                           rng.uniform(0, np.pi)) for _ in range(n)])
    w, d = rng.uniform(0.01, 0.08, n), rng.uniform(0.02, 0.05, n)
    got = collision_free(pts, T, w, d, None, sweep=0.05)
    centres, half = gripper_boxes(w, d, DEFAULT_GEOMETRY, sweep=0.05)
    local = np.einsum("nji,nmj->nmi", T[:, :3, :3], pts[None] - T[:, None, :3, 3])   # (n, M, 3)
    inside = np.all(np.abs(local[:, None] - centres[:, :, None]) <= half[:, :, None], -1)
    np.testing.assert_array_equal(got, ~inside.any(axis=(1, 2)))
    cnt = points_between_fingers(pts, T, w, d)
    lo = np.stack([d - 0.035, -w / 2, np.full(n, -0.011)], -1)[:, None]
    hi = np.stack([d, w / 2, np.full(n, 0.011)], -1)[:, None]
    np.testing.assert_array_equal(cnt, np.all((local >= lo) & (local <= hi), -1).sum(1))


def test_enclosing_widths_measure_the_points_between_the_pads() -> None:
    T = _topdown(0.0, 0.0, 0.10, 0.0)   # closing along world x; fingertips at z = 0.10 − d
    d = 0.03
    z = 0.10 - d + 0.01                 # 1 cm above the fingertips: between the pads
    box = np.array([[-0.02, 0.0, z], [0.015, 0.005, z], [0.0, -0.005, z]])   # 2 cm to one side
    far = np.array([[0.0, 0.0, z + 0.05]])                                  # behind the pads
    w = enclosing_widths(np.vstack([box, far]), np.stack([T, T]), [d, d], margin=0.004)
    closing = T[:3, 1]
    half = np.abs(box @ closing).max()
    np.testing.assert_allclose(w, 2 * half + 0.004)   # symmetric pads: twice the far side
    assert np.isnan(enclosing_widths(far, T[None], [d])[0])   # nothing between the pads
    edge = np.array([[0.04, 0.0, z]])   # inside the full opening: the stroke clips the width
    assert enclosing_widths(edge, T[None], [d], margin=0.02)[0] == DEFAULT_GEOMETRY.max_opening


def test_closing_extent_is_the_span_of_the_points_between_the_pads() -> None:
    T = _topdown(0.0, 0.0, 0.10, 0.0)
    d = 0.03
    z = 0.10 - d + 0.01
    closing = T[:3, 1]
    # A vessel's two walls 3.8 cm apart, the grasp centred on the near one: the span runs
    # from the near wall's outside to the far wall's, not symmetric about the centre.
    wall = np.array([[-0.003, 0.0, z], [0.003, 0.0, z], [0.035, 0.0, z], [0.041, 0.0, z]])
    far = np.array([[0.0, 0.0, z + 0.05]])   # behind the pads
    lo, hi = closing_extent(np.vstack([wall, far]), T[None], [d])
    y = wall @ closing
    np.testing.assert_allclose([lo[0], hi[0]], [y.min(), y.max()])
    np.testing.assert_allclose(enclosing_widths(wall, T[None], [d], margin=0.0),
                               min(2 * np.abs(y).max(), DEFAULT_GEOMETRY.max_opening))
    lo, hi = closing_extent(far, T[None], [d])
    assert np.isnan(lo[0]) and np.isnan(hi[0])


# --------------------------------------------------------------------------- antipodal
def test_table_height_estimate(three_objects) -> None:
    obs, _, _ = three_objects
    from simbench.geometry.pointcloud import depth_to_valid_points
    P = depth_to_valid_points(obs.depth, obs.K) @ obs.world_T_cam[:3, :3].T + obs.world_T_cam[:3, 3]
    assert abs(estimate_table_height(P[:, 2])) < 1e-3
    noisy = P[:, 2] + np.random.default_rng(0).normal(0, 0.002, len(P)) + 0.01
    assert abs(estimate_table_height(noisy) - 0.01) < 1.5e-3


def _on_box(gs, obs, box_pose):
    """World grasp poses and TCPs of the grasps whose TCP lies inside the box's footprint."""
    Tw = gs.to_world(obs.world_T_cam)
    tcp = grasp_to_tcp(Tw, gs.depths, DEFAULT_GEOMETRY.pad_length)[:, :3, 3]
    local = (tcp - box_pose[:3, 3]) @ box_pose[:3, :3]
    on = np.all(np.abs(local[:, :2]) < 0.03, 1) & (local[:, 2] > -0.04) & (local[:, 2] < 0.04)
    return Tw, local, on


def test_antipodal_finds_box_grasps(three_objects) -> None:
    obs, _, poses = three_objects
    det = get_detector("antipodal")
    assert isinstance(det, AntipodalDetector) and not det.needs_privileged
    det.reset(0)
    gs = det.detect(obs).validate()
    assert len(gs) > 0
    Tw, _, on = _on_box(gs, obs, poses[0])
    assert on.sum() >= 1
    box_R = poses[0][:3, :3]
    for i in np.flatnonzero(on):
        yb = box_R.T @ Tw[i, :3, 1]
        # closing axis ~perpendicular to two opposite faces (within the μ = 0.5 cone)
        assert max(abs(yb[0]), abs(yb[1])) > np.cos(np.arctan(0.5)) - 0.02
        assert gs.widths[i] >= 0.06 - 0.004
    best = np.flatnonzero(on)[np.argmax(gs.scores[on])]
    yb = box_R.T @ Tw[best, :3, 1]
    assert max(abs(yb[0]), abs(yb[1])) > np.cos(np.deg2rad(16))
    # deterministic given the reset seed
    det.reset(0)
    np.testing.assert_array_equal(det.detect(obs).array, gs.array)


def test_antipodal_blind_on_missing_depth(three_objects) -> None:
    obs, seg, poses = three_objects
    depth = obs.depth.copy()
    depth[seg == 0] = 0.0   # "glass": no depth on the box
    blind = Observation(rgb=obs.rgb, depth=depth, K=obs.K, world_T_cam=obs.world_T_cam)
    det = AntipodalDetector()
    det.reset(0)
    gs = det.detect(blind).validate()
    _, _, on = _on_box(gs, blind, poses[0])
    assert not on.any()
    assert len(gs) > 0   # the cylinder and the cup are still seen


def test_pixel_normals_match_sensing(three_objects) -> None:
    from simbench.detectors.antipodal import pixel_normals
    from simbench.geometry.pointcloud import normals_from_depth
    obs, _, _ = three_objects
    d = obs.depth.astype(np.float64)
    rng = np.random.default_rng(1)
    rows, cols = rng.integers(0, H, 500), rng.integers(0, W, 500)
    full = normals_from_depth(d, obs.K)[rows, cols]
    np.testing.assert_allclose(pixel_normals(d, obs.K, rows, cols), full, atol=1e-9)


def test_detectors_do_not_import_mujoco() -> None:
    import subprocess
    import sys
    # Every built-in detector module that exists (registry._BUILTIN_MODULES skips the others).
    code = ("import sys, importlib.util\n"
            "from simbench.api.registry import _BUILTIN_MODULES\n"
            "for m in _BUILTIN_MODULES:\n"
            "    if importlib.util.find_spec(m) is not None:\n"
            "        importlib.import_module(m)\n"
            "sys.exit(int('mujoco' in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_antipodal_empty_inputs() -> None:
    det = AntipodalDetector()
    table_only, _ = scene_obs([])
    zero = Observation(rgb=table_only.rgb, depth=np.zeros((H, W), np.float32), K=K,
                       world_T_cam=table_only.world_T_cam)
    assert len(det.detect(table_only)) == 0 and len(det.detect(zero)) == 0
