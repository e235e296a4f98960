"""GraspSet layout, frame conversions, validation and the grasp <-> TCP formula."""

from __future__ import annotations

import numpy as np
import pytest

from simbench.api.grasps import (
    GRASP_COLUMNS,
    GraspSet,
    InvalidGraspError,
    flip_about_approach,
    grasp_to_tcp,
    pose_matrix,
    tcp_to_grasp,
)


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    q *= np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1
    return q


@pytest.fixture
def grasps() -> GraspSet:
    rng = np.random.default_rng(0)
    n = 5
    return GraspSet.from_components(
        scores=rng.uniform(size=n), widths=rng.uniform(0.01, 0.08, size=n),
        R=random_rotations(n, rng), t=rng.normal(size=(n, 3)), depths=0.03,
        object_ids=np.arange(n))


def test_layout_matches_graspnet_columns(grasps: GraspSet) -> None:
    a = grasps.array
    assert a.shape == (5, GRASP_COLUMNS) and a.dtype == np.float64
    np.testing.assert_array_equal(a[:, 0], grasps.scores)
    np.testing.assert_array_equal(a[:, 1], grasps.widths)
    np.testing.assert_array_equal(a[:, 2], 0.02)  # default height, as graspnetAPI
    np.testing.assert_array_equal(a[:, 3], 0.03)
    np.testing.assert_array_equal(a[:, 4:13].reshape(-1, 3, 3), grasps.rotations)  # row-major
    np.testing.assert_array_equal(a[:, 13:16], grasps.translations)
    np.testing.assert_array_equal(grasps.object_ids, np.arange(5))
    assert not a.flags.writeable


def test_empty_and_indexing(grasps: GraspSet) -> None:
    assert len(GraspSet.empty()) == 0 and GraspSet.empty().array.shape == (0, 17)
    GraspSet.empty().validate()
    assert len(grasps[0]) == 1 and grasps[-1].array.shape == (1, 17)
    np.testing.assert_array_equal(grasps[-1].array, grasps.array[-1:])
    assert len(grasps[1:3]) == 2 and len(grasps[grasps.scores > 2]) == 0
    with pytest.raises(IndexError):
        grasps[5]


def test_sort_by_score_is_descending_and_stable() -> None:
    R = np.repeat(np.eye(3)[None], 4, axis=0)
    gs = GraspSet.from_components([0.2, 0.9, 0.2, 0.5], 0.05, R, np.zeros((4, 3)),
                                  object_ids=[0, 1, 2, 3])
    s = gs.sort_by_score()
    np.testing.assert_array_equal(s.scores, [0.9, 0.5, 0.2, 0.2])
    np.testing.assert_array_equal(s.object_ids, [1, 3, 0, 2])


def test_save_load_roundtrip_17_columns(tmp_path, grasps: GraspSet) -> None:
    path = tmp_path / "g.npy"
    grasps.save(path)
    raw = np.load(path)  # what graspnetAPI GraspGroup.from_npy does
    assert raw.shape == (5, 17) and raw.dtype == np.float64
    np.testing.assert_array_equal(GraspSet.load(path).array, grasps.array)
    np.save(tmp_path / "bad.npy", np.zeros((3, 16)))
    with pytest.raises(InvalidGraspError, match=r"shape \(N, 17\)"):
        GraspSet.load(tmp_path / "bad.npy")


def test_coerce_accepts_graspgroup_like(grasps: GraspSet) -> None:
    class FakeGraspGroup:
        grasp_group_array = grasps.array

    assert GraspSet.coerce(grasps) is grasps
    np.testing.assert_array_equal(GraspSet.coerce(FakeGraspGroup()).array, grasps.array)
    with pytest.raises(InvalidGraspError):
        GraspSet.coerce(None)


def test_to_world_composes_camera_pose(grasps: GraspSet) -> None:
    rng = np.random.default_rng(1)
    world_T_cam = pose_matrix(random_rotations(1, rng)[0], [0.5, -0.1, 0.7])
    w = grasps.to_world(world_T_cam)
    assert w.shape == (5, 4, 4)
    for i in range(5):
        np.testing.assert_allclose(w[i], world_T_cam @ grasps.poses()[i], atol=1e-12)


def test_validate_accepts_good(grasps: GraspSet) -> None:
    assert grasps.validate() is grasps


def _with(gs: GraspSet, row: int, col: int | slice, value) -> GraspSet:
    a = gs.array.copy()
    a[row, col] = value
    return GraspSet.from_array(a)


@pytest.mark.parametrize(
    ("row", "col", "value", "message"),
    [
        (2, 7, np.nan, r"grasp row 2: non-finite R10"),
        (1, 14, np.inf, r"grasp row 1: non-finite ty"),
        (3, slice(4, 13), (np.eye(3) * 1.01).ravel(), r"grasp row 3: rotation not orthonormal"),
        (0, slice(4, 13), np.diag([1.0, 1.0, -1.0]).ravel(), r"grasp row 0: rotation det = -1"),
        (4, 1, 0.09, r"grasp row 4: width 0.0900 m outside \[0, 0.0850\]"),
        (2, 1, -0.001, r"grasp row 2: width -0.0010"),
        (1, 3, -0.01, r"grasp row 1: negative depth"),
    ],
)
def test_validate_errors(grasps: GraspSet, row, col, value, message) -> None:
    with pytest.raises(InvalidGraspError, match=message) as info:
        _with(grasps, row, col, value).validate()
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


def test_validate_shape_and_tolerance(grasps: GraspSet) -> None:
    for bad in (np.zeros(17), np.zeros((2, 16)), np.zeros((1, 17, 1))):
        with pytest.raises(InvalidGraspError, match="shape"):
            GraspSet.from_array(bad).validate()
    _with(grasps, 0, 1, 0.085 + 5e-7).validate()  # tiny slack on the width bound
    with pytest.raises(InvalidGraspError, match=r"\(and 1 more rows\)"):
        _with(_with(grasps, 1, 3, -1.0), 3, 3, -1.0).validate()
    with pytest.raises(InvalidGraspError, match="not numeric"):
        GraspSet.from_array([["a"] * 17])


def test_grasp_to_tcp_known_pose() -> None:
    # Top-down grasp in the world: approach -z, closing along +x, z_g = x_g × y_g = -y.
    Rg = np.column_stack([[0, 0, -1], [1, 0, 0], [0, -1, 0]]).astype(float)
    g = pose_matrix(Rg, [0.4, 0.1, 0.05])
    tcp = grasp_to_tcp(g, depth=0.03, pad_length=0.04)
    np.testing.assert_allclose(tcp[:3, 2], [0, 0, -1])  # tcp z = approach
    np.testing.assert_allclose(tcp[:3, 1], [1, 0, 0])  # tcp y = closing
    np.testing.assert_allclose(tcp[:3, 0], np.cross(tcp[:3, 1], tcp[:3, 2]))
    np.testing.assert_allclose(tcp[:3, 0], [0, 1, 0])  # = -z_g
    # pad centre 0.03 - 0.02 = 0.01 m beyond t; fingertips at t + depth·x = z 0.02
    np.testing.assert_allclose(tcp[:3, 3], [0.4, 0.1, 0.04])
    np.testing.assert_allclose(tcp[:3, 3] + 0.02 * tcp[:3, 2], [0.4, 0.1, 0.02])
    assert np.linalg.det(tcp[:3, :3]) == pytest.approx(1.0)


def test_tcp_roundtrip_batched() -> None:
    rng = np.random.default_rng(2)
    g = pose_matrix(random_rotations(6, rng), rng.normal(size=(6, 3)))
    depths = rng.uniform(0, 0.04, size=6)
    tcp = grasp_to_tcp(g, depths, pad_length=0.022)
    assert tcp.shape == (6, 4, 4)
    np.testing.assert_allclose(tcp_to_grasp(tcp, depths, 0.022), g, atol=1e-12)
    np.testing.assert_allclose(grasp_to_tcp(tcp_to_grasp(tcp, depths, 0.022), depths, 0.022),
                               tcp, atol=1e-12)


def test_flip_about_approach_is_the_same_grasp() -> None:
    rng = np.random.default_rng(3)
    g = pose_matrix(random_rotations(1, rng)[0], rng.normal(size=3))
    f = flip_about_approach(g)
    np.testing.assert_allclose(f[:3, 0], g[:3, 0])  # same approach
    np.testing.assert_allclose(f[:3, 3], g[:3, 3])  # same centre
    w = 0.05  # the pads (t ± w/2·y) swap places: same contact set
    pads = lambda T: {tuple(np.round(T[:3, 3] + s * w / 2 * T[:3, 1], 12)) for s in (-1, 1)}  # noqa: E731
    assert pads(f) == pads(g)
    np.testing.assert_allclose(flip_about_approach(f), g, atol=1e-15)
    assert np.linalg.det(f[:3, :3]) == pytest.approx(1.0)
    # In the TCP frame the same flip is a rotation by pi about tcp z.
    np.testing.assert_allclose(grasp_to_tcp(f, 0.02, 0.03),
                               grasp_to_tcp(g, 0.02, 0.03) @ np.diag([-1.0, -1.0, 1.0, 1.0]),
                               atol=1e-12)
