"""Oracle detector on synthetic privileged observations (no simulator).

Meshes are trimesh primitives on the table plane z = 0; the virtual camera is 0.5 m above
the table looking down (camera z = world −z, OpenCV axes).
"""
from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from simbench.api import get_detector
from simbench.api.detector import Observation, Privileged
from simbench.api.grasps import grasp_to_tcp
from simbench.detectors.oracle.detector import OracleDetector
from simbench.geometry.gripper import DEFAULT_GEOMETRY, collision_free

H, W = 48, 64   # the oracle does not read images; small ones keep the test light
K = np.array([[61.5, 0.0, 31.5], [0.0, 61.5, 23.5], [0.0, 0.0, 1.0]])
PAD = DEFAULT_GEOMETRY.pad_length
COS_MU = np.cos(np.arctan(0.5))


def camera_pose(height: float = 0.5, yaw: float = 0.0, tilt: float = 0.0) -> np.ndarray:
    """world_T_cam looking down from ``height`` (OpenCV axes), optionally turned/tilted."""
    T = np.eye(4)
    base = np.diag([1.0, -1.0, -1.0])
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    ct, st = np.cos(tilt), np.sin(tilt)
    Rx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    T[:3, :3] = Rz @ Rx @ base
    T[:3, 3] = [0.02, -0.03, height]
    return T


def pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


def make_obs(meshes: list[trimesh.Trimesh], poses: list[np.ndarray], ids: list[int] | None = None,
             world_T_cam: np.ndarray | None = None) -> Observation:
    n = len(meshes)
    priv = Privileged(clean_depth=np.zeros((H, W), np.float32),
                      segmentation=np.full((H, W), -1, np.int32),
                      object_ids=np.asarray(ids if ids is not None else range(n)),
                      object_names=tuple(f"obj{i}" for i in range(n)),
                      object_poses=np.stack(poses),
                      object_meshes=tuple((m.vertices.copy(), m.faces.copy()) for m in meshes),
                      object_kinds=("general",) * n, table_height=0.0)
    T = camera_pose() if world_T_cam is None else world_T_cam
    return Observation(rgb=np.zeros((H, W, 3), np.uint8), depth=np.zeros((H, W), np.float32),
                       K=K, world_T_cam=T, privileged=priv)


BOX = trimesh.creation.box(extents=(0.06, 0.06, 0.08))
CUP = trimesh.creation.revolve(np.array([[0, 0], [0.035, 0], [0.04, 0.09], [0.036, 0.09],
                                         [0.031, 0.006], [0, 0.006]]), sections=40)


def world_tcp(gs, obs):
    Tw = gs.to_world(obs.world_T_cam)
    return Tw, grasp_to_tcp(Tw, gs.depths, PAD)


def test_registry_and_privileged_requirement() -> None:
    det = get_detector("oracle")
    assert isinstance(det, OracleDetector) and det.needs_privileged
    obs = make_obs([BOX], [pose(0, 0, 0.04)])
    bare = Observation(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam)
    with pytest.raises(ValueError, match="privileged"):
        det.detect(bare)


def test_box_grasps_straddle_the_box() -> None:
    box_pose = pose(0.05, -0.02, 0.04, yaw=0.4)
    obs = make_obs([BOX], [box_pose], ids=[7])
    gs = OracleDetector().detect(obs).validate()
    assert len(gs) >= 10
    assert set(gs.object_ids.tolist()) == {7}
    # camera frame: t_cam = R_cwᵀ (t_world − c) puts grasps ~0.4 m in front of the camera
    assert np.all(gs.translations[:, 2] > 0.3) and np.all(gs.translations[:, 2] < 0.55)
    Tw, tcp = world_tcp(gs, obs)
    Rb, cb = box_pose[:3, :3], box_pose[:3, 3]
    for i in range(len(gs)):
        y_box = Rb.T @ Tw[i, :3, 1]
        p_box = Rb.T @ (tcp[i, :3, 3] - cb)
        face = int(np.argmax(np.abs(y_box[:2])))
        # closing axis within the friction cone of a pair of opposite side faces
        assert abs(y_box[face]) >= COS_MU - 1e-6
        # pad centre inside the box, contact line on opposite faces: |p ± w/2·y| reaches them
        assert np.all(np.abs(p_box[:2]) < 0.03) and -0.04 < p_box[2] < 0.04
        c_plus = p_box + gs.widths[i] / 2 * y_box
        c_minus = p_box - gs.widths[i] / 2 * y_box
        assert c_plus[face] * c_minus[face] < 0
        assert min(abs(c_plus[face]), abs(c_minus[face])) >= 0.03 - 1e-6
        assert gs.widths[i] >= 0.06 - 1e-6
        # grasp centre (t) within the box footprint, fingertips above the table
        t_box = Rb.T @ (Tw[i, :3, 3] - cb)
        assert np.all(np.abs(t_box[:2]) < 0.03)
        assert (tcp[i, :3, 3] + PAD / 2 * Tw[i, :3, 0])[2] > 0.008
    best = int(np.argmax(gs.scores))
    assert abs(Tw[best, 2, 0] + 1) < 1e-6           # best is straight down
    assert np.all((gs.scores > 0) & (gs.scores <= 1))


def test_neighbour_collision_rejected() -> None:
    a, b = pose(0.0, 0.0, 0.04), pose(0.08, 0.0, 0.04)    # 6 cm boxes, 2 cm gap along x
    gs_pair = OracleDetector().detect(make_obs([BOX, BOX], [a, b]))
    gs_alone = OracleDetector().detect(make_obs([BOX], [a]))
    on_a = gs_pair[np.flatnonzero(gs_pair.object_ids == 0)]
    assert len(on_a) > 0
    Tw = on_a.to_world(camera_pose())
    # dense grid filling box B's volume: no returned grasp may sweep a gripper box into it
    g = np.linspace(-0.0299, 0.0299, 11)
    gz = np.linspace(-0.0399, 0.0399, 14)
    grid = np.stack(np.meshgrid(g, g, gz), -1).reshape(-1, 3) + b[:3, 3]
    assert collision_free(grid, Tw, on_a.widths, on_a.depths, None).all()
    # top-down grasps closing along x (a finger in the 2 cm gap) exist alone, not beside B
    def along_x(gs):
        T = gs.to_world(camera_pose())
        return np.sum((abs(T[:, 2, 0] + 1) < 1e-6) & (np.abs(T[:, 0, 1]) > 0.99))
    assert along_x(gs_alone) > 0 and along_x(on_a) == 0


def test_camera_frame_invariance_and_determinism() -> None:
    meshes, poses = [BOX, CUP], [pose(0.0, 0.0, 0.04, 0.2), pose(-0.12, 0.05, 0.0)]
    T2 = camera_pose(0.45, yaw=0.7, tilt=0.2)
    g1 = OracleDetector().detect(make_obs(meshes, poses))
    g2 = OracleDetector().detect(make_obs(meshes, poses, world_T_cam=T2))
    np.testing.assert_allclose(g1.to_world(camera_pose()), g2.to_world(T2), atol=1e-9)
    np.testing.assert_array_equal(g1.array, OracleDetector().detect(make_obs(meshes, poses)).array)


def test_mug_handle_is_an_obstacle() -> None:
    handle = trimesh.creation.box(extents=(0.03, 0.012, 0.05))
    handle.apply_translation([0.052, 0.0, 0.045])
    mug = trimesh.util.concatenate([CUP, handle])
    gs = OracleDetector().detect(make_obs([mug], [pose(0, 0, 0)])).validate()
    assert len(gs) > 0
    Tw = gs.to_world(camera_pose())
    g = np.linspace(-0.5, 0.5, 7)
    solid = np.stack(np.meshgrid(g * 0.029, g * 0.011, g * 0.049), -1).reshape(-1, 3)
    solid += [0.052, 0.0, 0.045]
    assert collision_free(solid, Tw, gs.widths, gs.depths, None).all()
    assert np.all(gs.widths <= 0.082 + 1e-9)


def test_eight_objects_runtime() -> None:
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=64)
    meshes, poses = [], []
    for i in range(8):
        m = [BOX, cyl, CUP][i % 3]
        z = {0: 0.04, 1: 0.05, 2: 0.0}[i % 3]
        meshes.append(m)
        poses.append(pose(-0.135 + 0.09 * (i % 4), -0.06 + 0.12 * (i // 4), z, 0.5 * i))
    obs = make_obs(meshes, poses)
    det = OracleDetector()
    t = time.perf_counter()
    gs = det.detect(obs).validate()
    elapsed = time.perf_counter() - t
    assert set(np.unique(gs.object_ids).tolist()) == set(range(8))
    assert elapsed < 3.0   # ~0.2 s here; loose for shared CI machines


def test_ungraspable_and_empty_scenes() -> None:
    wide = trimesh.creation.box(extents=(0.12, 0.12, 0.05))   # wider than the stroke
    gs = OracleDetector().detect(make_obs([wide], [pose(0, 0, 0.025)])).validate()
    assert len(gs) == 0
    obs = make_obs([BOX], [pose(0, 0, 0.04)])
    p = obs.privileged
    empty = Privileged(clean_depth=p.clean_depth, segmentation=p.segmentation,
                       object_ids=np.zeros(0, np.int64), object_names=(),
                       object_poses=np.zeros((0, 4, 4)), object_meshes=(), object_kinds=(),
                       table_height=0.0)
    bare = Observation(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam,
                       privileged=empty)
    assert len(OracleDetector().detect(bare)) == 0
