"""The gripper's point-in-box queries against brute force: every point in every grasp frame."""
import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from simbench.geometry.gripper import (
    _inside_rows,
    box_points,
    closing_extent,
    closing_region,
    collision_free,
    gripper_boxes,
    points_between_fingers,
    reduce_rows,
)


def _scene(seed: int, n_grasps: int = 150) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A table of points with two boxes on it, and grasps aimed around them at random tilts."""
    rng = np.random.default_rng(seed)
    table = np.c_[rng.uniform(-0.15, 0.15, 3000), rng.uniform(-0.15, 0.15, 3000), np.zeros(3000)]
    boxes = [np.c_[rng.uniform(cx - 0.02, cx + 0.02, 1500), rng.uniform(-0.03, 0.03, 1500),
                   rng.uniform(0.0, 0.06, 1500)] for cx in (-0.04, 0.05)]
    cloud = np.concatenate([table, *boxes])
    # Approach x mostly downward, tilted up to 60°, random in-plane angle; centres near the tops.
    down = Rotation.from_euler("y", 90, degrees=True)
    tilt = Rotation.from_rotvec(rng.normal(size=(n_grasps, 3)) * 0.5)
    R = (tilt * down * Rotation.from_euler("x", rng.uniform(0, np.pi, (n_grasps, 1)))).as_matrix()
    poses = np.tile(np.eye(4), (n_grasps, 1, 1))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = np.c_[rng.uniform(-0.08, 0.09, n_grasps), rng.uniform(-0.04, 0.04, n_grasps),
                            rng.uniform(0.03, 0.09, n_grasps)]
    return cloud, poses, rng.uniform(0.0, 0.085, n_grasps), rng.uniform(0.0, 0.04, n_grasps)


def _local(cloud: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, M, 3) every point in every grasp frame."""
    return np.einsum("nji,nmj->nmi", poses[:, :3, :3], cloud[None] - poses[:, None, :3, 3])


def _inside(local: np.ndarray, centres: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(N, B, M) point m inside box b of grasp n."""
    return np.all(np.abs(local[:, None] - centres[:, :, None]) <= half[:, :, None], axis=-1)


@pytest.mark.parametrize("seed", [0, 1])
def test_collision_free_is_brute_force(seed):
    cloud, poses, widths, depths = _scene(seed)
    centres, half = gripper_boxes(widths, depths, sweep=0.10)
    brute = ~_inside(_local(cloud, poses), centres, half).any(axis=(1, 2))
    got = collision_free(cloud, poses, widths, depths, table_height=None)
    assert 0.1 < brute.mean() < 0.9  # both outcomes occur
    np.testing.assert_array_equal(got, brute)


@pytest.mark.parametrize("seed", [0, 1])
def test_closing_extent_and_point_count_are_brute_force(seed):
    cloud, poses, widths, depths = _scene(seed)
    local = _local(cloud, poses)
    c, h = closing_region(np.full(len(poses), 0.085), depths)
    inside = _inside(local, c, h)[:, 0]
    y = np.where(inside, local[..., 1], np.nan)
    lo, hi = closing_extent(cloud, poses, depths)
    some = inside.any(axis=1)
    assert 0.1 < some.mean() < 1.0
    np.testing.assert_array_equal(lo[some], np.nanmin(y[some], axis=1))
    np.testing.assert_array_equal(hi[some], np.nanmax(y[some], axis=1))
    assert np.isnan(lo[~some]).all() and np.isnan(hi[~some]).all()
    c, h = closing_region(widths, depths)
    np.testing.assert_array_equal(points_between_fingers(cloud, poses, widths, depths),
                                  _inside(local, c, h)[:, 0].sum(axis=1))


def test_box_points_lists_each_grasps_own_box():
    """Boxes of different sizes per grasp (as the outline slab's widths): every point inside
    its grasp's box is listed, and nothing else."""
    cloud, poses, widths, depths = _scene(5)
    centres = np.c_[depths - 0.02, np.zeros(len(poses)), np.zeros(len(poses))]
    half = np.c_[np.full(len(poses), 0.02), widths / 2, np.full(len(poses), 0.011)]
    inside = _inside(_local(cloud, poses), centres[:, None], half[:, None])[:, 0]
    grasp, rel = box_points(cloud, poses, centres, half, cKDTree(cloud))
    listed = {(int(g), *np.round(r, 12)) for g, r in zip(grasp, rel)}
    local = _local(cloud, poses)
    want = {(int(g), *np.round(local[g, m], 12)) for g, m in zip(*np.nonzero(inside))}
    assert len(want) > 1000 and listed == want


def test_grasp_frame_coordinates_are_the_einsum_floats():
    cloud, poses, _, _ = _scene(2, n_grasps=40)
    rng = np.random.default_rng(3)
    grasp, index = rng.integers(0, 40, 5000), rng.integers(0, len(cloud), 5000)
    want = np.einsum("nji,nj->ni", poses[grasp, :3, :3], cloud[index] - poses[grasp, :3, 3])
    centres, half = rng.normal(size=(40, 3)) * 0.02, rng.uniform(0.01, 0.08, (40, 3))
    inside = np.all(np.abs(want - centres[grasp]) <= half[grasp], axis=1)
    assert 0.05 < inside.mean() < 0.95
    rows, rel = _inside_rows(poses, grasp, cloud, index, centres, half)
    np.testing.assert_array_equal(rows, np.flatnonzero(inside))
    np.testing.assert_array_equal(rel, want[inside])


def test_reduce_rows_takes_rows_in_any_order():
    rows = np.array([3, 0, 3, 1, 0])
    vals = np.array([5.0, -1.0, 2.0, 7.0, 4.0])
    np.testing.assert_array_equal(reduce_rows(np.minimum, rows, vals, 5, np.nan),
                                  [-1.0, 7.0, np.nan, 2.0, np.nan])
    np.testing.assert_array_equal(reduce_rows(np.maximum, rows, vals, 5, -np.inf),
                                  [4.0, 7.0, -np.inf, 5.0, -np.inf])
    with pytest.raises(ValueError, match="np.minimum or np.maximum"):
        reduce_rows(np.add, rows, vals, 5, 0.0)
    # the cloud tree may be passed in and reused
    cloud, poses, widths, depths = _scene(4, n_grasps=20)
    tree = cKDTree(cloud)
    np.testing.assert_array_equal(collision_free(cloud, poses, widths, depths, None, tree=tree),
                                  collision_free(cloud, poses, widths, depths, None))
