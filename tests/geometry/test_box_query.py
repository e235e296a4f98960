"""Point-in-box queries against brute force: every point in every grasp frame."""
import numpy as np
import pytest
from box_scenes import box_scene, grasp_frame_points, inside_boxes
from scipy.spatial import cKDTree

from simbench.geometry import box_query
from simbench.geometry.box_query import _inside_rows, box_points, reduce_rows
from simbench.geometry.gripper import collision_free


def test_box_points_lists_each_grasps_own_box():
    """Boxes of different sizes per grasp (as the outline slab's widths): every point inside
    its grasp's box is listed, and nothing else."""
    cloud, poses, widths, depths = box_scene(5)
    centres = np.c_[depths - 0.02, np.zeros(len(poses)), np.zeros(len(poses))]
    half = np.c_[np.full(len(poses), 0.02), widths / 2, np.full(len(poses), 0.011)]
    inside = inside_boxes(grasp_frame_points(cloud, poses), centres[:, None], half[:, None])[:, 0]
    grasp, rel = box_points(cloud, poses, centres, half, cKDTree(cloud))
    listed = {(int(g), *np.round(r, 12)) for g, r in zip(grasp, rel)}
    local = grasp_frame_points(cloud, poses)
    want = {(int(g), *np.round(local[g, m], 12)) for g, m in zip(*np.nonzero(inside))}
    assert len(want) > 1000 and listed == want


@pytest.mark.parametrize("block", [1 << 16, 700])
def test_grasp_frame_coordinates_are_the_einsum_floats(block, monkeypatch):
    monkeypatch.setattr(box_query, "_BLOCK", block)  # 700: pairs go through in several blocks
    cloud, poses, _, _ = box_scene(2, n_grasps=40)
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
    cloud, poses, widths, depths = box_scene(4, n_grasps=20)
    tree = cKDTree(cloud)
    np.testing.assert_array_equal(collision_free(cloud, poses, widths, depths, None, tree=tree),
                                  collision_free(cloud, poses, widths, depths, None))


def test_a_box_thinner_than_the_smallest_piece_is_listed_whole():
    """A slab between two close depths (1e-9 m thick) is listed without cutting it into slivers."""
    cloud, poses, widths, depths = box_scene(6, n_grasps=30)
    centres = np.c_[depths, np.zeros(30), np.zeros(30)]
    half = np.c_[np.full(30, 1e-9), np.full(30, 0.04), np.full(30, 0.011)]
    cloud = np.concatenate([cloud, (poses[:, :3, :3] @ centres[:, :, None])[:, :, 0] + poses[:, :3, 3]])
    grasp, rel = box_points(cloud, poses, centres, half, cKDTree(cloud))
    inside = inside_boxes(grasp_frame_points(cloud, poses), centres[:, None], half[:, None])[:, 0]
    assert inside.sum() >= 30 and sorted(set(grasp.tolist())) == sorted(set(np.nonzero(inside)[0].tolist()))
