"""Attempt thumbnails: the executed grasp lands where the camera saw it, coloured by its outcome, in a few kB."""

from __future__ import annotations

import cv2
import numpy as np

from simbench.api.grasps import pose_matrix
from simbench.harness.thumbnail import SIZE, attempt_thumbnail, gripper_polyline

K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
# Camera 0.5 m above the origin looking straight down (OpenCV axes: z forward = world -z).
WORLD_T_CAM = pose_matrix(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 0.5]))
DOWN = np.diag([1.0, -1.0, -1.0])  # TCP z (approach) pointing down, closing along world -y


def _frame() -> tuple[np.ndarray, np.ndarray]:
    rgb = np.full((480, 640, 3), 200, np.uint8)
    depth = np.full((480, 640), 0.5, np.float32)
    depth[200:280, 280:360] = 0.45  # an object under the camera
    return rgb, depth


def _decode(jpeg: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None and img.shape == (SIZE[1], 2 * SIZE[0], 3)
    return img


def test_the_fingers_are_drawn_where_the_grasp_projects_in_the_outcome_colour() -> None:
    rgb, depth = _frame()
    x_off, width = 0.1, 0.06  # grasp 10 cm to the camera's right, pad centre 5 cm above the table
    tcp = pose_matrix(DOWN, np.array([x_off, 0.0, 0.05]))
    img = _decode(attempt_thumbnail(rgb, depth, K, WORLD_T_CAM, "collision", tcp, width))
    panel = img[:, :SIZE[0]].astype(int)
    # Fingertips (white dots) 17.5 mm below the pad centre: 0.4675 m from the camera.
    z_tip = 0.5 - (0.05 - 0.0175)
    white = (panel > 235).all(axis=-1)
    rows, cols = np.nonzero(white)
    assert abs(cols.mean() - (319.5 + 600 * x_off / z_tip) * SIZE[0] / 640) < 2
    top, bottom = rows[rows < rows.mean()].mean(), rows[rows > rows.mean()].mean()
    assert abs((bottom - top) - 600 * width / z_tip * SIZE[1] / 480) < 3  # the two tips, the width apart
    red = (panel[..., 2] > 150) & (panel[..., 1] < 90) & (panel[..., 0] < 90)  # collision: #d62728
    assert red[5:-5, 5:-5].sum() > 20  # fingers, palm and stem in the outcome colour
    assert red[:3, :].mean() > 0.9  # and the border


def test_an_attempt_without_a_grasp_has_its_frame_and_border_only() -> None:
    rgb, depth = _frame()
    img = _decode(attempt_thumbnail(rgb, depth, K, WORLD_T_CAM, "no_grasp"))
    assert abs(int(img[60, 80, 0]) - 200) < 10  # the grey frame, nothing drawn on it
    depth_panel = img[10:-10, SIZE[0] + 10:-10]
    assert depth_panel.std() > 10  # the object stands out of the colourised depth


def test_gripper_segments_follow_the_tcp() -> None:
    tcp = pose_matrix(DOWN, np.array([0.3, 0.1, 0.2]))
    segs = gripper_polyline(tcp, 0.04)
    tips = segs[0, 0], segs[1, 0]
    assert np.isclose(np.linalg.norm(tips[0] - tips[1]), 0.04)
    assert np.allclose(np.mean(tips, axis=0), [0.3, 0.1, 0.2 - 0.0175])  # fingertips 17.5 mm below the pad centre


def test_a_thumbnail_is_a_few_kilobytes() -> None:
    rgb, depth = _frame()
    rng = np.random.default_rng(0)
    rgb = np.clip(rgb + rng.normal(0, 20, rgb.shape), 0, 255).astype(np.uint8)  # a textured frame
    assert len(attempt_thumbnail(rgb, depth, K, WORLD_T_CAM, "success", pose_matrix(DOWN, np.zeros(3)), 0.05)) < 15_000
