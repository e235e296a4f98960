"""HUDR (Yin et al., docs/references.md): RANSAC, DBSCAN, the corner construction, the classical segmenter measured
against ground truth, and the detector on real rendered table4 frames."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from frames import fraction_on_objects, rendered_frame

from simbench.api import get_detector
from simbench.api.detector import Observation
from simbench.detectors.hudr.grasp_from_plane import (
    PlaneGrasp,
    corner_grasp,
    plane_rectangle,
    top_plane,
    toward_vertical,
)
from simbench.detectors.hudr.planes import consistent_cluster, dbscan, ransac_plane
from simbench.detectors.hudr.segmentation import segment


def _blind(obs: Observation) -> Observation:
    """The frame without ground truth: the detector cannot read ``privileged``."""
    return dataclasses.replace(obs, privileged=None)


def test_ransac_recovers_plane_with_outliers() -> None:
    rng = np.random.default_rng(3)
    n_true = np.array([0.1, -0.05, -1.0])
    n_true /= np.linalg.norm(n_true)
    d_true = 0.4
    # 600 points on the plane (1 mm noise along n) + 400 uniform outliers in a 20 cm box.
    xy = rng.uniform(-0.1, 0.1, (600, 2))
    z = (-d_true - n_true[0] * xy[:, 0] - n_true[1] * xy[:, 1]) / n_true[2]
    on = np.column_stack([xy, z]) + rng.normal(0, 0.001, (600, 1)) * n_true
    off = rng.uniform([-0.1, -0.1, 0.3], [0.1, 0.1, 0.5], (400, 3))
    off = off[np.abs(off @ n_true + d_true) > 0.01]
    plane = ransac_plane(np.vstack([on, off]), np.random.default_rng(0))
    assert plane is not None
    sign = np.sign(plane.normal @ n_true)
    angle = np.degrees(np.arccos(min(1.0, abs(plane.normal @ n_true))))
    assert angle < 1.5
    assert abs(sign * plane.offset - d_true) < 0.002
    inl = plane.inliers
    assert np.mean(inl < 600) == 1.0                          # no outlier taken
    assert np.sum(inl < 600) >= 0.95 * 600                    # |noise| < 3 mm: 99.7 %
    assert ransac_plane(np.zeros((2, 3)), np.random.default_rng(0)) is None


def test_ransac_is_seeded() -> None:
    pts = np.random.default_rng(1).normal(size=(300, 3)) * [0.05, 0.05, 0.002]
    a = ransac_plane(pts, np.random.default_rng(7))
    b = ransac_plane(pts, np.random.default_rng(7))
    assert a is not None and b is not None
    assert np.array_equal(a.inliers, b.inliers) and np.allclose(a.normal, b.normal)


def test_dbscan_and_consistency_check() -> None:
    def patch(cx: float, n: int) -> np.ndarray:            # n x n grid, 2 mm spacing, z = 0.4
        g = np.arange(n) * 0.002
        u, v = np.meshgrid(g, g)
        return np.column_stack([cx + u.ravel(), v.ravel(), np.full(n * n, 0.4)])
    big, small = patch(0.0, 20), patch(0.1, 12)              # 400 and 144 points, 6 cm apart
    noise = np.array([[0.05, 0.2, 0.4], [-0.2, 0.1, 0.3]])
    pts = np.vstack([small, noise, big])                     # cluster 0 is the biggest anyway
    lab = dbscan(pts, eps=0.01, min_pts=8)
    assert set(lab[:144]) == {1} and set(lab[146:]) == {0} and list(lab[144:146]) == [-1, -1]
    assert np.array_equal(dbscan(pts[::-1], eps=0.01, min_pts=8), lab[::-1])   # order-free
    ok, clusters = consistent_cluster(lab, min_size=30)
    assert not ok and [len(c) for c in clusters] == [400, 144]     # split into two objects
    ok, clusters = consistent_cluster(lab[144:], min_size=30)      # noise + one object
    assert ok and len(clusters) == 1 and len(clusters[0]) == 400


def test_corner_construction_on_known_rectangle() -> None:
    # A 60 x 40 mm top face 0.4 m in front of a camera looking straight at it, long side
    # at 30 degrees in the image plane.
    phi = np.deg2rad(30.0)
    e_long = np.array([np.cos(phi), np.sin(phi), 0.0])
    e_short = np.array([-np.sin(phi), np.cos(phi), 0.0])
    s, t = np.meshgrid(np.linspace(-0.03, 0.03, 61), np.linspace(-0.02, 0.02, 41))
    centre = np.array([0.02, -0.01, 0.4])
    pts = centre + s.reshape(-1, 1) * e_long + t.reshape(-1, 1) * e_short
    plane = top_plane(pts, up=np.array([0.0, 0.0, -1.0]), rng=np.random.default_rng(0))
    assert plane is not None and plane.inliers.size == len(pts)
    pg = corner_grasp(plane_rectangle(pts, plane), away=np.array([0.0, 0.0, 1.0]))
    assert np.allclose(pg.R[:, 0], [0, 0, 1], atol=1e-6)            # V = V_ab x V_ac
    assert abs(abs(pg.R[:, 1] @ e_short) - 1) < 1e-5                # closes across the long sides
    assert abs(np.linalg.det(pg.R) - 1) < 1e-9
    assert abs(pg.theta - phi) < np.deg2rad(0.1)                    # arctan of the long side
    assert abs(pg.width - 0.040) < 2e-4 and abs(pg.long_side - 0.060) < 2e-4
    assert np.allclose(pg.centre, centre, atol=2e-4)


@pytest.mark.parametrize("closing_up", [0.0, 0.3])
def test_turned_toward_vertical_keeps_the_closing_axis(closing_up: float) -> None:
    # A grasp approaching 40 deg from straight down (down = -up); its closing axis y is level,
    # or rises by 0.3 rad, which bounds how close to vertical a turn about y can get.
    up = np.array([0.0, 0.0, 1.0])
    a = np.deg2rad(40.0)
    x = np.array([np.sin(a), 0.0, -np.cos(a)])
    y = np.array([0.0, np.cos(closing_up), np.sin(closing_up)])
    y -= (y @ x) * x
    y /= np.linalg.norm(y)
    pg = PlaneGrasp(R=np.stack([x, y, np.cross(x, y)], 1), centre=np.zeros(3), theta=0.0, width=0.04,
                    long_side=0.06)
    for tilt in (0.0, 15.0):
        t = toward_vertical(pg, up, tilt)
        assert t is not None
        R = t.R
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R[:, 1], y, atol=1e-12)          # same closing axis
        got = np.degrees(np.arccos(-R[:, 0] @ up))
        best = np.degrees(np.arcsin(abs(y @ up)))                    # nearest a turn about y gets
        assert got == pytest.approx(max(tilt, best), abs=1e-6)
        assert got < 40.0
    assert toward_vertical(pg, up, 37.0) is None                     # within tilt + 5 deg already


def _iou_per_object(labels: np.ndarray, obs: Observation) -> np.ndarray:
    gt = obs.privileged.segmentation
    out = []
    for i in obs.privileged.object_ids:
        m = gt == i
        if not m.any():
            continue
        ious = [np.sum(m & (labels == k)) / np.sum(m | (labels == k))
                for k in np.unique(labels[m]) if k >= 0]
        out.append(max(ious, default=0.0))
    return np.asarray(out)


@pytest.mark.parametrize("track, min_matched", [("general", 5 / 7), ("transparent", 2 / 7)])
def test_segmentation_vs_ground_truth(track: str, min_matched: float) -> None:
    # Measured on scene 1 (docs/detectors/hudr.md): general 6/7 objects at IoU >= 0.5,
    # transparent 3/7; thresholds one object below.
    obs = rendered_frame(track, 1)
    seg = segment(obs.rgb, obs.depth, obs.K, np.random.default_rng(0))
    assert seg is not None
    assert np.degrees(np.arccos(abs(seg.table_normal @ obs.cam_T_world[:3, 2]))) < 1.0
    iou = _iou_per_object(seg.labels, obs)
    assert np.mean(iou >= 0.5) >= min_matched - 1e-9


@pytest.mark.parametrize("track, min_on", [("general", 0.8), ("transparent", 0.5)])
def test_detector_on_rendered_frame(track: str, min_on: float) -> None:
    obs = rendered_frame(track, 1)
    det = get_detector("hudr")
    det.reset(0)
    gs = det.detect(_blind(obs))
    gs.validate()
    assert len(gs) >= (3 if track == "general" else 1)
    assert np.all(gs.array[:, 1] <= 0.085) and np.all(gs.array[:, 1] > 0.01)
    # Approaches roughly along the view (the wrist camera looks straight down here).
    approach = gs.array[:, 4:13].reshape(-1, 3, 3)[:, :, 0]
    assert np.all(approach[:, 2] > 0.7)
    assert fraction_on_objects(gs, obs) >= min_on
    det.reset(0)
    assert np.array_equal(det.detect(_blind(obs)).array, gs.array)   # deterministic
    # The stage counts add up: the kept grasps are the output, each stage a subset of the last.
    st = det.last_stages
    assert st is not None and st.kept.sum() == len(gs)
    assert np.all((st.kept <= st.free) & (st.free <= st.candidates) & (st.planes <= st.clusters))
    assert np.all(st.candidates[st.planes == 0] == 0)


@pytest.mark.parametrize("tilt_deg", [0.0, 3.0, 8.0])
def test_tilted_top_keeps_every_finger_corner_off_the_table(tilt_deg: float) -> None:
    # A 30 mm tall, 50 mm wide top whose fitted plane is tilted a few degrees (RANSAC on noisy
    # depth): every candidate must pass the collision check's table test, which tests the
    # corners of the finger boxes (3 mm), with nothing else in the scene.
    from simbench.detectors.hudr.candidates import plane_candidates
    from simbench.detectors.hudr.grasp_from_plane import PlaneGrasp
    from simbench.geometry.gripper import collision_free

    a = np.radians(tilt_deg)
    x = np.array([0.0, np.sin(a), -np.cos(a)])          # approach, tilted about the world x axis
    y = np.array([0.0, np.cos(a), np.sin(a)])            # closing axis, tilted with it
    R = np.stack([x, y, np.cross(x, y)], axis=1)
    up, table_offset = np.array([0.0, 0.0, 1.0]), 0.0    # camera frame = world here
    centre = np.array([0.0, 0.0, 0.030])
    cluster = centre + np.stack(np.meshgrid(np.linspace(-0.02, 0.02, 9), np.linspace(-0.025, 0.025, 11),
                                            [0.0]), -1).reshape(-1, 3)
    pg = PlaneGrasp(R=R, centre=centre, theta=0.0, width=0.05, long_side=0.05)
    C = plane_candidates(pg, cluster, 1.0, up, table_offset)
    assert len(C.score) > 0
    poses = np.tile(np.eye(4), (len(C.score), 1, 1))
    poses[:, :3, :3], poses[:, :3, 3] = C.R, C.t
    assert collision_free(np.zeros((0, 3)), poses, C.width, C.depth, 0.0).all()


def test_detector_empty_inputs() -> None:
    det = get_detector("hudr")
    obs = Observation(rgb=np.zeros((48, 64, 3), np.uint8), depth=np.zeros((48, 64), np.float32),
                      K=np.array([[60.0, 0, 32], [0, 60, 24], [0, 0, 1]]), world_T_cam=np.eye(4))
    assert len(det.detect(obs)) == 0
    flat = dataclasses.replace(obs, depth=np.full((48, 64), 0.5, np.float32))
    assert len(det.detect(flat)) == 0                                # table only


def test_hudr_does_not_import_mujoco() -> None:
    code = "import sys, simbench.detectors.hudr.detector; sys.exit(int('mujoco' in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
