"""Listing slab by slab answers the closing extent at each depth, bit for bit."""
import numpy as np
from box_scenes import box_scene
from scipy.spatial import cKDTree

from simbench.geometry.closing_points import ClosingPoints
from simbench.geometry.gripper import closing_extent


def test_extent_at_every_depth_in_the_range_equals_closing_extent():
    cloud, poses, _, own = box_scene(7)
    tree = cKDTree(cloud)
    pads = ClosingPoints(cloud, tree, poses)
    rng = np.random.default_rng(1)
    ids = rng.integers(0, len(poses), 400)          # repeats: a pose asked at two depths
    # Deepest first (step 2's order), then shallower, then deeper again: slabs below and above.
    for depths in (np.full(len(ids), 0.04), own[ids], rng.uniform(0.0, 0.06, len(ids))):
        lo, hi = pads.extent(ids, depths)
        want_lo, want_hi = closing_extent(cloud, poses[ids], depths, tree=tree)
        assert np.isfinite(want_lo).sum() > 100 and np.isnan(want_lo).sum() > 10
        np.testing.assert_array_equal(lo, want_lo)
        np.testing.assert_array_equal(hi, want_hi)


def test_a_pose_with_no_points_has_no_extent():
    cloud, poses, _, own = box_scene(2, n_grasps=5)
    far = poses.copy()
    far[:, :3, 3] += 10.0
    lo, hi = ClosingPoints(cloud, cKDTree(cloud), far).extent(np.arange(5), own)
    assert np.isnan(lo).all() and np.isnan(hi).all()
