"""The gripper's collision check and closing-region measurements against brute force."""
import numpy as np
import pytest
from box_scenes import box_scene, grasp_frame_points, inside_boxes

from simbench.geometry.gripper import (
    FREE,
    TABLE,
    closing_extent,
    closing_region,
    collision_free,
    collision_points,
    gripper_boxes,
    points_between_fingers,
)


@pytest.mark.parametrize("seed", [0, 1])
def test_collision_free_is_brute_force(seed):
    cloud, poses, widths, depths = box_scene(seed)
    centres, half = gripper_boxes(widths, depths, sweep=0.10)
    brute = ~inside_boxes(grasp_frame_points(cloud, poses), centres, half).any(axis=(1, 2))
    got = collision_free(cloud, poses, widths, depths, table_height=None)
    assert 0.1 < brute.mean() < 0.9  # both outcomes occur
    np.testing.assert_array_equal(got, brute)


@pytest.mark.parametrize("seed", [0, 1])
def test_collision_points_name_a_point_inside_whatever_the_hint(seed):
    """A hit names a cloud point inside one of the grasp's boxes; a hint (any point, inside or
    not) changes which point, never whether there is one; below the table is TABLE."""
    cloud, poses, widths, depths = box_scene(seed)
    centres, half = gripper_boxes(widths, depths, sweep=0.10)
    inside = inside_boxes(grasp_frame_points(cloud, poses), centres, half).any(axis=1)   # (N, M)
    rng = np.random.default_rng(seed)
    hints = [None, rng.integers(-1, len(cloud), len(poses)),
             np.array([np.flatnonzero(r)[-1] if r.any() else -1 for r in inside])]
    for hint in hints:
        got = collision_points(cloud, poses, widths, depths, None, hint=hint)
        np.testing.assert_array_equal(got == FREE, ~inside.any(axis=1))
        hit = np.flatnonzero(got >= 0)
        assert hit.size > 10 and inside[hit, got[hit]].all()
    named = collision_points(cloud, poses, widths, depths, None, hint=hints[2])
    np.testing.assert_array_equal(named[named >= 0], hints[2][named >= 0])       # the hint is used
    low = collision_points(cloud, poses, widths, depths, table_height=0.5)
    assert (low == TABLE).all()


@pytest.mark.parametrize("seed", [0, 1])
def test_closing_extent_and_point_count_are_brute_force(seed):
    cloud, poses, widths, depths = box_scene(seed)
    local = grasp_frame_points(cloud, poses)
    c, h = closing_region(np.full(len(poses), 0.085), depths)
    inside = inside_boxes(local, c, h)[:, 0]
    y = np.where(inside, local[..., 1], np.nan)
    lo, hi = closing_extent(cloud, poses, depths)
    some = inside.any(axis=1)
    assert 0.1 < some.mean() < 1.0
    np.testing.assert_array_equal(lo[some], np.nanmin(y[some], axis=1))
    np.testing.assert_array_equal(hi[some], np.nanmax(y[some], axis=1))
    assert np.isnan(lo[~some]).all() and np.isnan(hi[~some]).all()
    c, h = closing_region(widths, depths)
    np.testing.assert_array_equal(points_between_fingers(cloud, poses, widths, depths),
                                  inside_boxes(local, c, h)[:, 0].sum(axis=1))
