"""Camera model, render passes and point clouds (simbench.sensing.camera / pointcloud).

A self-contained scene: a camera 0.5 m above a table top (z = 0) looking straight down,
an opaque box, a transparent cylinder (alpha 0.3, group 2, with a group-3 collision twin),
a glossy sphere, a tilted glossy plate, a 3 mm marker sphere and a collision-only box.
"""
# ruff: noqa: I001  (simbench must be imported before mujoco: it sets MUJOCO_GL=egl)
from __future__ import annotations

import simbench  # noqa: F401
import mujoco
import numpy as np
import pytest

from simbench.sensing.camera import Intrinsics, RGBDCamera, camera_pose_opencv
from simbench.geometry.pointcloud import (
    depth_to_points,
    depth_to_valid_points,
    normals_from_depth,
    transform_points,
)

W, H = 640, 480
CAM_POS = np.array([0.02, -0.01, 0.5])
MARKER = np.array([0.12, -0.17, 0.0])  # centre of a 3 mm sphere half sunk into the table
GLASS_TOP = 0.10
XML = f"""
<mujoco>
  <visual><global offwidth="{W}" offheight="{H}"/></visual>
  <worldbody>
    <light pos="0.3 0.2 1.5" dir="-0.2 -0.1 -1"/>
    <camera name="wrist" pos="{CAM_POS[0]} {CAM_POS[1]} {CAM_POS[2]}" xyaxes="0 -1 0 1 0 0" fovy="58"/>
    <camera name="offaxis" pos="{CAM_POS[0]} {CAM_POS[1]} {CAM_POS[2]}" xyaxes="0 -1 0 1 0 0"
            resolution="{W} {H}" sensorsize="0.0064 0.0048" focalpixel="500 520" principalpixel="25 -15"/>
    <camera name="side" pos="0 -1 0.3" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <geom name="table" type="box" size="0.6 0.6 0.02" pos="0 0 -0.02" rgba="0.6 0.5 0.4 1" group="0"/>
    <geom name="box" type="box" size="0.03 0.03 0.03" pos="0.09 0.07 0.03" rgba="0.8 0.2 0.2 1" group="1"/>
    <geom name="glass" type="cylinder" size="0.035 0.05" pos="-0.08 0.05 0.05" rgba="0.8 0.9 1 0.3" group="2"/>
    <geom name="glass_col" type="cylinder" size="0.035 0.05" pos="-0.08 0.05 0.05" group="3"/>
    <geom name="ball" type="sphere" size="0.03" pos="0.0 -0.09 0.03" rgba="0.7 0.7 0.75 1" group="1"/>
    <geom name="plate" type="box" size="0.04 0.04 0.004" pos="0.1 -0.08 0.04" euler="0 35 0" rgba="0.3 0.6 0.3 1" group="1"/>
    <geom name="marker" type="sphere" size="0.003" pos="{MARKER[0]} {MARKER[1]} {MARKER[2]}" rgba="0 0 0 1" group="1"/>
    <geom name="col_only" type="box" size="0.03 0.03 0.05" pos="-0.1 -0.1 0.05" group="3"/>
  </worldbody>
</mujoco>"""
OBJECTS = {"box": 0, "glass": 1, "glass_col": 1, "ball": 2, "plate": 3, "marker": 4}
KINDS = ("general", "transparent", "glossy", "glossy", "general")


def build_scene() -> tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]:
    model = mujoco.MjSpec.from_string(XML).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom_object = np.full(model.ngeom, -1, np.int32)
    for name, idx in OBJECTS.items():
        geom_object[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)] = idx
    return model, data, geom_object


@pytest.fixture(scope="module")
def scene():
    model, data, geom_object = build_scene()
    with RGBDCamera(model, geom_object, object_kinds=KINDS, width=W, height=H) as cam:
        yield model, data, cam, cam.render(data)


def _world_to_pixel(frame, p_world: np.ndarray) -> np.ndarray:
    p_cam = transform_points(frame.cam_T_world, p_world)
    return frame.intrinsics.project(p_cam)


def test_intrinsics_from_fovy_match_the_rendered_camera(scene):
    frame = scene[3]
    ref = Intrinsics.from_fovy(np.deg2rad(58.0), W, H)
    assert ref.cx == (W - 1) / 2 and ref.cy == (H - 1) / 2
    assert ref.fx == ref.fy == pytest.approx(H / (2 * np.tan(np.deg2rad(29.0))))
    got = frame.intrinsics
    for a in ("fx", "fy", "cx", "cy"):
        assert getattr(got, a) == pytest.approx(getattr(ref, a), abs=1e-3)
    assert np.allclose(got.K, [[ref.fx, 0, ref.cx], [0, ref.fy, ref.cy], [0, 0, 1]], atol=1e-3)


def _marker_centroid(frame) -> np.ndarray:
    v, u = np.nonzero(frame.segmentation == OBJECTS["marker"])
    assert len(u) > 10, "marker not visible"
    return np.array([u.mean(), v.mean()])


def test_known_point_projects_where_it_is_rendered(scene):
    _, _, _, frame = scene
    uv = _world_to_pixel(frame, MARKER)
    assert np.abs(_marker_centroid(frame) - uv).max() < 0.3
    # The depth there is the marker's top, 3 mm above the table.
    u, v = np.round(uv).astype(int)
    assert frame.depth[v, u] == pytest.approx(CAM_POS[2] - 0.003, abs=5e-4)


def test_projection_with_sensor_intrinsics_and_offset_principal_point():
    model, data, geom_object = build_scene()
    with RGBDCamera(model, geom_object, camera="offaxis", width=W, height=H) as cam:
        frame = cam.render(data)
    k = frame.intrinsics
    assert (k.fx, k.fy) == (pytest.approx(500, abs=1e-2), pytest.approx(520, abs=1e-2))
    assert abs(k.cx - (W - 1) / 2) > 10 and abs(k.cy - (H - 1) / 2) > 5  # really off-centre
    assert np.abs(_marker_centroid(frame) - _world_to_pixel(frame, MARKER)).max() < 0.3


def test_depth_is_z_depth_not_ray_length(scene):
    _, _, _, frame = scene
    # Table corners are ~0.33 rad off-axis: a ray length would read 0.5 / cos ≈ 0.53 m.
    for v, u in ((2, 2), (2, W - 3), (H - 3, 2), (H - 3, W - 3)):
        assert frame.depth[v, u] == pytest.approx(CAM_POS[2], abs=1e-4)
    assert frame.depth.dtype == np.float32


def test_backprojected_table_lands_on_the_table_plane(scene):
    _, _, _, frame = scene
    table = (frame.segmentation == -1) & (frame.depth > 0)
    pts_world = transform_points(frame.world_T_cam, depth_to_points(frame.depth, frame.K)[table])
    assert np.abs(pts_world[:, 2]).max() < 1e-3
    box = frame.segmentation == OBJECTS["box"]
    top = transform_points(frame.world_T_cam, depth_to_points(frame.depth, frame.K)[box])
    assert np.median(top[:, 2]) == pytest.approx(0.06, abs=1e-3)
    top = top[np.abs(top[:, 2] - 0.06) < 1e-3]  # the top face (one side face is visible too)
    assert np.abs(top[:, :2] - [0.09, 0.07]).max() < 0.03 + 1e-3
    assert np.median(top[:, :2], axis=0) == pytest.approx([0.09, 0.07], abs=1e-3)


def test_camera_pose_is_opencv(scene):
    model, data, cam, frame = scene
    T = camera_pose_opencv(model, data, cam.cam_id)
    assert np.allclose(T, frame.world_T_cam)
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(T[:3, 3], CAM_POS)
    assert np.allclose(R[:, 2], [0, 0, -1])  # z forward: looking down
    assert np.allclose(R[:, 0], [0, -1, 0])  # x right: the camera's xyaxes first axis
    assert np.allclose(R[:, 1], [-1, 0, 0])  # y down: minus the camera's MuJoCo up axis
    assert np.allclose(frame.cam_T_world @ frame.world_T_cam, np.eye(4))


def test_background_depth_hides_only_the_transparent_visual(scene):
    _, _, _, frame = scene
    glass = frame.segmentation == OBJECTS["glass"]
    assert glass.sum() > 1000
    # Glass top at 0.10 m is seen in depth; the background pass sees the table behind it.
    assert np.median(frame.depth[glass]) == pytest.approx(CAM_POS[2] - GLASS_TOP, abs=1e-3)
    assert np.median(frame.depth_background[glass]) == pytest.approx(CAM_POS[2], abs=1e-3)
    gap = frame.depth_background[glass] - frame.depth[glass]
    assert gap.min() > -1e-6 and np.mean(gap > 0.01) > 0.8  # the wall's foot is near the table
    assert np.array_equal(frame.depth[~glass], frame.depth_background[~glass])


def test_segmentation_labels_objects_and_skips_collision_geoms(scene):
    _, _, _, frame = scene
    seg = frame.segmentation
    assert seg.dtype == np.int32 and seg.shape == (H, W)
    assert set(np.unique(seg)) == {-1, 0, 1, 2, 3, 4}
    for name, centre in (("box", [0.09, 0.07, 0.06]), ("ball", [0.0, -0.09, 0.06])):
        u, v = np.round(_world_to_pixel(frame, np.array(centre))).astype(int)
        assert seg[v, u] == OBJECTS[name]
    # The group-3 box is never rendered: the table shows there.
    u, v = np.round(_world_to_pixel(frame, np.array([-0.1, -0.1, 0.1]))).astype(int)
    assert seg[v, u] == -1 and frame.depth[v, u] == pytest.approx(CAM_POS[2], abs=1e-4)


def test_segmentation_read_with_the_depth_equals_renderers_own_segmentation_pass(scene):
    """The depth pass's id colours decode to exactly what a separate segmentation draw gives."""
    model, data, cam, frame = scene
    r = mujoco.Renderer(model, height=H, width=W)
    try:
        r.update_scene(data, cam.cam_id, cam._opt_all)
        r.enable_segmentation_rendering()
        ids = r.render()
    finally:
        r.close()
    lut = np.append(np.asarray(cam._geom_object[:-1]), np.int32(-1))
    geom = np.where(ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[..., 0], -1)
    assert np.array_equal(frame.segmentation, lut[geom])
    assert not np.array_equal(frame.segmentation, frame.segmentation[::-1])  # the flip matters


def test_rgb_and_nothing_hit_is_invalid_depth():
    model, data, geom_object = build_scene()
    with RGBDCamera(model, geom_object, camera="side", width=64, height=48) as cam:
        frame = cam.render(data)
    assert frame.rgb.shape == (48, 64, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth[0].max() == 0.0  # sky above the table edge: invalid, not far plane
    assert frame.depth[-1].min() > 0.0  # the table is hit in the bottom row
    cam.close()  # idempotent


def test_rgb_looks_like_the_scene(scene):
    _, _, _, frame = scene
    rgb = frame.rgb.astype(float)
    box = frame.segmentation == OBJECTS["box"]
    red = rgb[box].mean(axis=0)
    assert red[0] > 1.5 * red[1] and red[0] > 1.5 * red[2]  # the red box is red
    assert rgb.std() > 5.0


def test_points_and_normals(scene):
    _, _, _, frame = scene
    pts = depth_to_points(frame.depth, frame.K)
    assert pts.shape == (H, W, 3)
    assert np.allclose(pts[..., 2], frame.depth, atol=1e-6)
    flat = depth_to_valid_points(frame.depth, frame.K)
    assert np.array_equal(flat, pts[frame.depth > 0])
    n = normals_from_depth(frame.depth, frame.K)
    assert np.allclose(np.linalg.norm(n[100:110, 100:110], axis=-1), 1.0)
    # The table faces the camera: normal (0, 0, -1) in the OpenCV camera frame.
    assert np.allclose(n[100:110, 100:110], [0, 0, -1], atol=1e-3)
    # Tilted plate: its normal makes 35° with the vertical.
    plate = frame.segmentation == OBJECTS["plate"]
    n_world = n[plate] @ frame.world_T_cam[:3, :3].T
    ang = np.degrees(np.arccos(np.clip(np.median(n_world[:, 2]), -1, 1)))
    assert ang == pytest.approx(35.0, abs=1.0)
    assert np.all(np.einsum("hwc,hwc->hw", n, pts)[frame.depth > 0] <= 1e-9)  # toward camera


def test_normals_are_zero_at_invalid_and_edge_pixels():
    K = Intrinsics.from_fovy(np.deg2rad(60), 40, 30).K
    depth = np.full((30, 40), 0.5, np.float32)
    depth[10:20, 10:20] = 0.0
    depth[:, 30:] = 0.3
    n = normals_from_depth(depth, K, window=1)
    assert np.all(n[10:20, 10:20] == 0) and np.all(n[9, 10:20] == 0) and np.all(n[0] == 0)
    assert np.all(n[:, 29:31] == 0)  # the 0.2 m step is a discontinuity, not a surface
    assert np.allclose(n[5, 5], [0, 0, -1])


def test_transform_points_roundtrip():
    rng = np.random.default_rng(1)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R.reshape(3, 3), rng.normal(size=3)
    p = rng.normal(size=(5, 7, 3))
    Tinv = np.linalg.inv(T)
    assert np.allclose(transform_points(Tinv, transform_points(T, p)), p)
    with pytest.raises(ValueError):
        transform_points(T, p[..., :2])


def test_fill_holes_takes_the_nearest_rim_depth_and_stops_at_max_px():
    from simbench.geometry.depth_holes import fill_holes

    d = np.full((40, 40), 0.8, np.float32)  # table
    d[10:20, 10:20] = 0.5  # an object in front...
    d[12:18, 12:18] = 0.0  # ...with a 6-px hole in it
    d[25:39, 25:39] = 0.0  # a 14-px hole in the table
    f = fill_holes(d, 3)
    assert np.all(f[12:18, 12:18] == np.float32(0.5))  # filled from the nearer rim, 3 px deep
    valid = d > 0
    assert np.array_equal(f[valid], d[valid])  # measured depth never changes
    assert np.all(f[25:28, 25:39] == np.float32(0.8)) and np.all(f[28:36, 28:36] == 0)
    assert np.array_equal(fill_holes(d, 0), d)


def test_local_hole_share_reads_the_missing_share_around_each_projected_point():
    from simbench.geometry.depth_holes import local_hole_share

    K = np.array([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]])
    valid = np.ones((80, 100), bool)
    valid[30:51, 40:61] = False  # a 21×21 hole centred on pixel (u, v) = (50, 40)
    pts = np.array([[0.0, 0.0, 0.5],      # projects to the hole's centre
                    [0.2, 0.15, 0.5],     # pixel (90, 70): far from it
                    [0.0, 0.0, -0.5],     # behind the camera
                    [0.0, 0.0, 0.5]])
    share = local_hole_share(valid, K, pts, window_px=21)
    np.testing.assert_allclose(share, [1.0, 0.0, 0.0, 1.0])
    assert local_hole_share(valid, K, pts[:1], window_px=41)[0] == pytest.approx(441 / 1681, abs=1e-6)


def test_fill_dense_holes_fills_blotchy_glass_but_not_a_thin_shadow():
    from simbench.geometry.depth_holes import fill_dense_holes, fill_holes

    d = np.full((80, 80), 0.8, np.float32)  # table
    d[10:40, 10:40] = 0.5  # "glass" in front, most of it missing in blobs...
    d[14:36, 14:36] = 0.0
    d[50:70, 40:60] = 0.5  # an opaque box with a 2-px stereo shadow on its left
    d[50:70, 38:40] = 0.0
    f = fill_dense_holes(d, 15, min_share=0.2, window_px=21)  # corner 0.27, shadow ≤ 0.1
    assert np.all(f[14:36, 14:36] == np.float32(0.5))  # the dense hole is filled
    assert np.all(f[50:70, 38:40] == 0)  # the thin shadow stays as the sensor gave it
    valid = d > 0
    assert np.array_equal(f[valid], d[valid])
    assert np.array_equal(fill_dense_holes(d, 15, 0.0), fill_holes(d, 15))  # no gate = every hole
