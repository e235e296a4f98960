"""The blind-finger share: only grasps whose swept fingers cross pixels without depth are blind."""
import numpy as np
import pytest

from simbench.geometry.depth_holes import finger_blind_share, local_hole_share

K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
# Camera 0.5 m above the world origin looking straight down (optical z = world −Z).
CAM = np.eye(4)
CAM[:3, :3] = np.diag([1.0, -1.0, -1.0])
CAM[:3, 3] = (0, 0, 0.5)


def _top_down(x: float, y: float, z: float) -> np.ndarray:
    """Grasp pose approaching straight down (x_g = −Z), closing along world Y (z_g = +X)."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
    T[:3, 3] = (x, y, z)
    return T


def _pixel(x: float, y: float, z: float) -> tuple[int, int]:
    """(column, row) of world point (x, y, z) in the test camera."""
    p = (np.array([x, y, z]) - CAM[:3, 3]) @ CAM[:3, :3]
    return int(round(K[0, 0] * p[0] / p[2] + K[0, 2])), int(round(K[1, 1] * p[1] / p[2] + K[1, 2]))


def test_a_hole_under_one_finger_makes_only_that_grasp_blind() -> None:
    valid = np.ones((480, 640), dtype=bool)
    poses = np.stack([_top_down(0.0, 0.0, 0.05), _top_down(0.15, 0.0, 0.05)])
    widths, depths = np.array([0.05, 0.05]), np.array([0.02, 0.02])
    assert np.all(finger_blind_share(valid, K, CAM, poses, widths, depths) == 0)
    # The +y finger of the first grasp sits at y ∈ [0.035, 0.055] (opening 0.07 / 2 + 20 mm):
    # blank the pixels around it.
    u, v = _pixel(0.0, 0.045, 0.05)
    valid[v - 15:v + 15, u - 15:u + 15] = False
    share = finger_blind_share(valid, K, CAM, poses, widths, depths)
    assert 0.05 < share[0] <= 0.5  # one finger of two, and only part of its sweep
    assert share[1] == 0
    # A hole between the fingers (where the object is) is not the fingers' business.
    valid[:] = True
    u, v = _pixel(0.0, 0.0, 0.05)
    valid[v - 10:v + 10, u - 10:u + 10] = False
    assert finger_blind_share(valid, K, CAM, poses, widths, depths)[0] == 0


def test_local_hole_share_reads_the_window_and_ignores_points_behind_the_camera() -> None:
    valid = np.ones((480, 640), dtype=bool)
    valid[200:280, 280:360] = False
    pts = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, -0.5], [0.4, 0.3, 0.5]])  # centre, behind, far corner
    share = local_hole_share(valid, K, pts)
    assert share[0] == pytest.approx(1.0)
    assert share[1] == 0 and share[2] == 0
