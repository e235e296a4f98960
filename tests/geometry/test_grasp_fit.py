"""simbench.geometry.grasp_fit: widths, centres and depths fitted to a synthetic cloud."""

from __future__ import annotations

import numpy as np
import pytest
from box_scenes import box_scene

from simbench.api.grasps import GraspSet
from simbench.geometry.grasp_fit import DepthView, FitConfig, fit_grasps, fit_graspset
from simbench.geometry.gripper import DEFAULT_GEOMETRY

TABLE = 0.0


def _topdown(x: float, y: float, z: float) -> np.ndarray:
    """Grasp pose: approach −z, closing +x, centre (x, y, z)."""
    T = np.eye(4)
    T[:3, :3] = np.stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]], 1)   # columns x, y, z = x × y
    T[:3, 3] = [x, y, z]
    return T


def _block(x0: float, x1: float, y0: float, y1: float, z1: float, step: float = 0.002) -> np.ndarray:
    """Points on the top and the four sides of an axis-aligned block standing on the table."""
    xs, ys, zs = (np.arange(a, b + 1e-9, step) for a, b in ((x0, x1), (y0, y1), (TABLE + step, z1)))
    top = np.stack(np.meshgrid(xs, ys, [z1], indexing="ij"), -1).reshape(-1, 3)
    sx = np.stack(np.meshgrid([x0, x1], ys, zs, indexing="ij"), -1).reshape(-1, 3)
    sy = np.stack(np.meshgrid(xs, [y0, y1], zs, indexing="ij"), -1).reshape(-1, 3)
    return np.vstack([top, sx, sy])


def _table(half: float = 0.15, step: float = 0.004) -> np.ndarray:
    g = np.arange(-half, half + 1e-9, step)
    return np.stack(np.meshgrid(g, g, [TABLE], indexing="ij"), -1).reshape(-1, 3)


def _two_blocks_from_above() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two 5 cm blocks 20 cm apart on the table, a top-down grasp on each, and a 640 × 480
    camera 0.5 m above the first looking straight down: (cloud, poses, K, world_T_cam)."""
    box = _block(-0.015, 0.015, -0.015, 0.015, 0.05)
    cloud = np.vstack([box, box + [0.2, 0, 0], _table(0.3)])
    poses = np.stack([_topdown(0.0, 0.0, 0.05), _topdown(0.2, 0.0, 0.05)])
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    cam = np.eye(4)
    cam[:3, :3] = np.diag([1.0, -1.0, -1.0])
    cam[:3, 3] = (0, 0, 0.5)
    return cloud, poses, K, cam


def test_recentre_moves_a_rim_grasp_to_the_middle_of_a_vessel() -> None:
    # Two 4 mm walls of a 4 cm vessel, 8 cm tall; the proposal sits on the near wall.
    walls = np.vstack([_block(-0.002, 0.002, -0.02, 0.02, 0.08), _block(0.034, 0.038, -0.02, 0.02, 0.08)])
    cloud = np.vstack([walls, _table()])
    T = _topdown(0.0, 0.0, 0.08)
    plain = fit_grasps(T[None], [0.02], [0.05], cloud, TABLE, FitConfig(width_margin=0.01, collision_check=False))
    centred = fit_grasps(T[None], [0.02], [0.05], cloud, TABLE,
                         FitConfig(width_margin=0.01, recentre=True, collision_check=False))
    # Symmetric about the near wall, the pads need twice the far wall's offset: the stroke.
    assert plain.widths[0] == pytest.approx(DEFAULT_GEOMETRY.max_opening)
    np.testing.assert_allclose(plain.poses[0], T)
    # Recentred: midway between the outer faces (x = −2 mm and 38 mm), width = span + margin.
    assert centred.poses[0, 0, 3] == pytest.approx(0.018, abs=1e-9)
    np.testing.assert_allclose(centred.poses[0, 1:3, 3], T[1:3, 3])
    assert centred.widths[0] == pytest.approx(0.040 + 0.01, abs=1e-9)


def test_deepen_takes_the_deepest_free_depth_above_the_table() -> None:
    box = _block(-0.015, 0.015, -0.015, 0.015, 0.03)   # 3 cm cube
    cloud = np.vstack([box, _table()])
    T = _topdown(0.0, 0.0, 0.03)                        # centre on the top face
    cfg = FitConfig(recentre=True, deepen_to=0.06)
    fit = fit_grasps(np.stack([T, T]), [0.01, 0.02], [0.05, 0.05], cloud, TABLE, cfg)
    assert fit.free.all()
    # Fingertips at 3 cm − depth: 6 and 5 cm would go through the table (the swept boxes'
    # corners must stay 3 mm above it), so both take 2 cm, the 1 cm one coming up from its own.
    np.testing.assert_allclose(fit.depths, [0.02, 0.02])
    shallow = fit_grasps(T[None], [0.01], [0.05], cloud, TABLE, FitConfig(recentre=True))
    assert shallow.depths[0] == pytest.approx(0.01)


def test_grasps_where_depth_is_missing_keep_their_own_depth() -> None:
    # Two 5 cm blocks 20 cm apart seen from 0.5 m above; the depth around the second's top is
    # blanked (as on glass): with deepen_hole_share only the first deepens.
    cloud, poses, K, cam = _two_blocks_from_above()
    valid = np.ones((480, 640), dtype=bool)
    u = int(round(600 * 0.2 / 0.45 + 320))
    valid[230:250, u - 10:u + 10] = False                # 400 of the 961 pixels around it
    args = (poses, [0.01, 0.01], [0.05, 0.05], cloud, TABLE)
    view = DepthView(valid, K, cam)
    np.testing.assert_allclose(fit_grasps(*args, FitConfig(deepen_to=0.03), view=view).depths, [0.03, 0.03])
    kept = fit_grasps(*args, FitConfig(deepen_to=0.03, deepen_hole_share=0.15), view=view)
    assert kept.free.all()
    np.testing.assert_allclose(kept.depths, [0.03, 0.01])
    np.testing.assert_allclose(fit_grasps(*args, FitConfig(deepen_to=0.03, deepen_hole_share=0.5),
                                          view=view).depths, [0.03, 0.03])


def test_a_finger_on_a_neighbour_is_dropped() -> None:
    box = _block(-0.015, 0.015, -0.015, 0.015, 0.05)
    neighbour = _block(0.058, 0.09, -0.015, 0.015, 0.06)   # where the +x finger comes down
    cloud = np.vstack([box, neighbour, _table()])
    T = _topdown(0.0, 0.0, 0.05)
    # Without the width step the full pre-shape (85 mm) puts the +x finger (inner face at
    # 42.5 mm, 2 cm thick) on the neighbour; with it the measured 3 cm + 2 cm width (pads
    # pre-shaped 2 cm wider still, the geometry's clearance) keeps it at 35-55 mm.
    wide = fit_grasps(T[None], [0.02], [0.085], cloud, TABLE, FitConfig(measure_width=False))
    fitted = fit_grasps(T[None], [0.02], [0.085], cloud, TABLE, FitConfig())
    assert not wide.free[0]
    assert fitted.free[0] and fitted.widths[0] == pytest.approx(0.03 + 0.02, abs=1e-9)


def test_blind_fingers_demote_only_with_a_view_and_a_factor() -> None:
    # A camera 0.5 m above the box looking down; blank the pixels where the +x finger
    # sweeps (inner face 35 mm out at the fitted 5 cm width): that grasp is blind, the one
    # with the same box 20 cm away is not.
    cloud, poses, K, cam = _two_blocks_from_above()
    valid = np.ones((480, 640), dtype=bool)
    u = int(round(600 * 0.045 / 0.45 + 320))
    valid[225:255, u - 15:u + 15] = False
    view = DepthView(valid, K, cam)
    args = (poses, [0.02, 0.02], [0.085, 0.085], cloud, TABLE)
    on = fit_grasps(*args, FitConfig(blind_score=0.5), view=view)
    assert on.free.all()
    np.testing.assert_array_equal(on.score_factor, [0.5, 1.0])
    np.testing.assert_array_equal(fit_grasps(*args, FitConfig(), view=view).score_factor, [1.0, 1.0])
    np.testing.assert_array_equal(fit_grasps(*args, FitConfig(blind_score=0.5)).score_factor, [1.0, 1.0])
    with pytest.raises(ValueError, match="blind_score"):
        FitConfig(blind_score=1.5)


def _tilted(pose: np.ndarray, deg: float) -> np.ndarray:
    """``pose`` turned about its closing axis (world x) by ``deg``, centre kept."""
    a = np.radians(deg)
    turn = np.array([[1.0, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    out = pose.copy()
    out[:3, :3] = turn @ pose[:3, :3]
    return out


def test_steep_approaches_are_demoted_past_the_tilt_limit_only() -> None:
    # Three free grasps on separate boxes, tilted 0, 30 and 40 degrees from straight down.
    box = _block(-0.015, 0.015, -0.015, 0.015, 0.05)
    cloud = np.vstack([box + [dx, 0, 0] for dx in (0.0, 0.2, 0.4)] + [_table(0.6)])
    poses = np.stack([_tilted(_topdown(dx, 0.0, 0.05), deg) for dx, deg in ((0.0, 0), (0.2, 30), (0.4, 40))])
    args = (poses, [0.02] * 3, [0.085] * 3, cloud, TABLE)
    on = fit_grasps(*args, FitConfig(steep_score=0.5, steep_deg=35.0))
    assert on.free.all()
    np.testing.assert_array_equal(on.score_factor, [1.0, 1.0, 0.5])
    np.testing.assert_array_equal(fit_grasps(*args, FitConfig(steep_score=0.5, steep_deg=25.0)).score_factor,
                                  [1.0, 0.5, 0.5])
    np.testing.assert_array_equal(fit_grasps(*args, FitConfig()).score_factor, [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="steep_score"):
        FitConfig(steep_score=-0.1)


def test_fit_graspset_keeps_order_and_camera_frame() -> None:
    # Camera 0.5 m above the table looking down; a grasp on a box and one on bare table.
    world_T_cam = np.eye(4)
    world_T_cam[:3, :3] = np.diag([1.0, -1.0, -1.0])
    world_T_cam[2, 3] = 0.5
    K = np.array([[600.0, 0, 160], [0, 600.0, 120], [0, 0, 1]])
    u, v = np.meshgrid(np.arange(320), np.arange(240))
    x, y = (u - 160) / 600 * 0.5, -(v - 120) / 600 * 0.5   # world x, y of table pixels
    on_box = (np.abs(x) <= 0.015) & (np.abs(y) <= 0.015)
    depth = np.where(on_box, 0.47, 0.5)
    R_cam = world_T_cam[:3, :3].T @ _topdown(0, 0, 0)[:3, :3]
    t = np.array([[0.0, 0.0, 0.47], [0.08, 0.0, 0.5]])        # camera frame: box top, table
    gs = GraspSet.from_components([0.9, 0.8], [0.04, 0.04], np.stack([R_cam, R_cam]), t, depths=0.02)
    out = fit_graspset(gs, depth, K, world_T_cam, FitConfig(recentre=True, deepen_to=0.04))
    assert len(out) == 1 and out.scores[0] == pytest.approx(0.9)   # the table grasp hits the table
    np.testing.assert_allclose(out.translations[0, :2], [0.0, 0.0], atol=1e-3)
    assert 0.03 <= out.widths[0] <= 0.085 and out.depths[0] >= 0.02


def test_each_grasp_is_fitted_as_if_alone_and_repeats_once() -> None:
    """The full fit (width, recentre, deepen, collision, outline) of a set with repeated
    proposals, as a network decodes several depth cells at one pose, equals fitting every
    grasp on its own: the repeats are fitted once and share the answer bit for bit."""
    cloud, poses, widths, depths = box_scene(3, n_grasps=40)
    rng = np.random.default_rng(0)
    # Each pose three times: twice with one (depth, width), once with another; depths on
    # 1 cm cells, so the repeats also meet at step 2's trial depths.
    order = rng.permutation(120)
    rep, variant = np.repeat(np.arange(40), 3)[order], np.tile([0, 0, 1], 40)[order]
    depths = np.round(rng.uniform(0.0, 0.04, (40, 2)), 2)[rep, variant]
    widths = rng.uniform(0.0, 0.085, (40, 2))[rep, variant]
    cfg = FitConfig(recentre=True, deepen_to=0.04, oblique_score=0.5)
    fit = fit_grasps(poses[rep], depths, widths, cloud, 0.0, cfg)
    for k, i in enumerate(rep):
        one = fit_grasps(poses[i:i + 1], depths[k:k + 1], widths[k:k + 1], cloud, 0.0, cfg)
        assert np.array_equal(fit.poses[k], one.poses[0]) and fit.depths[k] == one.depths[0]
        assert fit.widths[k] == one.widths[0] and fit.free[k] == one.free[0]
        assert fit.score_factor[k] == one.score_factor[0]
    assert fit.free.any() and not fit.free.all() and (fit.score_factor < 1).any()
