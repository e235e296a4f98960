"""The contact-outline angle: flat faces and diameters meet the pads square, rim chords do not."""
import numpy as np
import pytest

from simbench.geometry.box_query import box_points
from simbench.geometry.gripper import closing_extent
from simbench.geometry.silhouette import outline_angles


def _top_down(x: float, y: float, z: float) -> np.ndarray:
    """Grasp pose approaching straight down (x_g = −Z), closing along world Y (z_g = +X)."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
    T[:3, 3] = (x, y, z)
    return T


def _cylinder(radius: float, height: float, step: float = 0.001) -> np.ndarray:
    """Wall and top-disk points of an upright cylinder on z = 0, axis on world Z."""
    ang = np.arange(0, 2 * np.pi, step / radius)
    zs = np.arange(0, height, step)
    wall = np.stack(np.broadcast_arrays(radius * np.cos(ang)[:, None], radius * np.sin(ang)[:, None],
                                        zs[None]), -1).reshape(-1, 3)
    g = np.arange(-radius, radius, step)
    xx, yy = np.meshgrid(g, g)
    disk = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, height)])[np.hypot(xx, yy).ravel() < radius]
    return np.vstack([wall, disk])


def test_box_face_and_cylinder_diameter_are_square_a_rim_chord_is_oblique():
    box = np.stack(np.meshgrid(np.arange(-0.03, 0.03, 0.001), np.arange(-0.025, 0.025, 0.001),
                               np.arange(0, 0.08, 0.002)), -1).reshape(-1, 3)
    cyl = _cylinder(0.035, 0.1)
    phi_box = outline_angles(box, _top_down(0, 0, 0.08)[None], 0.07, 0.02)
    phi_diameter = outline_angles(cyl, _top_down(0, 0, 0.1)[None], 0.085, 0.02)
    phi_chord = outline_angles(cyl, _top_down(0.025, 0, 0.1)[None], 0.07, 0.02)
    assert np.degrees(phi_box).max() < 2
    assert np.degrees(phi_diameter).max() < 12  # the 22 mm pad spans ±18° of a 35 mm circle
    # y(z) = sqrt(r² − z²) at z = 25 mm: |dy/dz| = 25 / 24.5, about 45°.
    assert np.degrees(phi_chord).min() == pytest.approx(45, abs=8)


def test_an_empty_slab_has_no_angle_and_box_points_match_closing_extent():
    cyl = _cylinder(0.035, 0.1)
    far = outline_angles(cyl, _top_down(0.5, 0.5, 0.1)[None], 0.07, 0.02)
    assert np.isnan(far).all()
    assert outline_angles(np.zeros((0, 3)), _top_down(0, 0, 0.1)[None], 0.07, 0.02).shape == (1, 2)
    poses = np.stack([_top_down(0, 0, 0.1), _top_down(0.02, 0.01, 0.1)])
    lo, hi = closing_extent(cyl, poses, [0.02, 0.02])
    from scipy.spatial import cKDTree
    c = np.tile([[0.02 - 0.0175, 0, 0]], (2, 1))
    h = np.tile([[0.0175, 0.0425, 0.011]], (2, 1))
    grasp, rel = box_points(cyl, poses, c, h, cKDTree(cyl))
    for i in range(2):
        assert rel[grasp == i, 1].min() == lo[i] and rel[grasp == i, 1].max() == hi[i]


def test_fit_step_4_demotes_the_chord_grasp_only():
    from simbench.geometry.grasp_fit import FitConfig, fit_grasps

    cyl = _cylinder(0.035, 0.1)
    poses = np.stack([_top_down(0, 0, 0.1), _top_down(0.025, 0, 0.1)])
    cfg = FitConfig(width_margin=0.01, oblique_score=0.5, collision_check=False)
    fit = fit_grasps(poses, [0.02, 0.02], [0.08, 0.08], cyl, None, cfg)
    assert fit.free.all()
    np.testing.assert_array_equal(fit.score_factor, [1.0, 0.5])
    off = fit_grasps(poses, [0.02, 0.02], [0.08, 0.08], cyl, None, FitConfig(collision_check=False))
    np.testing.assert_array_equal(off.score_factor, [1.0, 1.0])
