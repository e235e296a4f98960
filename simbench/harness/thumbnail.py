"""Attempt thumbnails: what the detector saw and the grasp the robot executed, a few kB each.

One JPEG per attempt, 320 × 120: the wrist RGB frame and the depth the detector saw (the
noisy one, colourised over its 2nd-98th percentile, at least 15 cm: near red, far blue,
invalid black), both downscaled to 160 × 120. On
both, the executed grasp is drawn by projecting the 2F-85 in the TCP frame (z the approach,
y the closing axis, origin at the pad centre) with the frame's ``K`` and pose:

- the two fingers at ``±width / 2``, from the fingertips (17.5 mm past the pad centre) back
  to the palm plate (47.5 mm behind it; ``simbench.geometry.gripper.GripperGeometry``);
- the palm bar joining them, and the approach stem 7 cm back from the palm.

Colour and a 3-pixel border say the outcome (:data:`simbench.api.records.OUTCOME_COLOURS`).
An attempt that executed nothing (no_grasp, detector_error, unreachable) gets the frame and
the border only.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.api.records import OUTCOME_COLOURS
from simbench.geometry.gripper import DEFAULT_GEOMETRY

__all__ = ["SIZE", "JPEG_QUALITY", "THUMBNAILS_DIR", "attempt_thumbnail", "draw_gripper", "gripper_polyline",
           "thumbnail_path"]

SIZE = (160, 120)  # (w, h) of each panel
JPEG_QUALITY = 80
_G = DEFAULT_GEOMETRY
_TIP = _G.pad_length / 2               # fingertips ahead of the pad centre (m)
_PALM = _G.pad_length / 2 - _G.palm_offset  # palm plate face behind it
_STEM = 0.07
THUMBNAILS_DIR = "thumbnails"
DEPTH_SPAN = 0.15  # m, the least depth range one colour ramp covers


def thumbnail_path(run_dir: Path, key: tuple[str, int, int], attempt: int) -> Path:
    """``RUN/thumbnails/<track>-sNN-tNN-aNN.jpg`` of attempt ``attempt`` of episode ``key``."""
    track, scene, trial = key
    return Path(run_dir) / THUMBNAILS_DIR / f"{track}-s{scene:02d}-t{trial:02d}-a{attempt:02d}.jpg"


def gripper_polyline(tcp: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    """(6, 2, 3) world segments of the drawn gripper for a 4×4 TCP pose and grasp width."""
    h = width / 2
    local = np.array([
        [[0, h, _TIP], [0, h, _PALM]], [[0, -h, _TIP], [0, -h, _PALM]],   # fingers
        [[0, h, _PALM], [0, -h, _PALM]],                                  # palm
        [[0, 0, _PALM], [0, 0, _PALM - _STEM]],                           # approach stem
        [[0, h, _TIP], [0, h, _TIP]], [[0, -h, _TIP], [0, -h, _TIP]],     # fingertip dots
    ])
    return local @ tcp[:3, :3].T + tcp[:3, 3]


def draw_gripper(image: NDArray[np.uint8], tcp: NDArray[np.float64], width: float, K: NDArray[np.float64],
                 world_T_cam: NDArray[np.float64], colour: tuple[int, int, int], scale: float = 1.0,
                 thickness: int = 2) -> bool:
    """Draw the 2F-85 at TCP pose ``tcp`` (4×4 world) and ``width`` on ``image`` (BGR, in place).

    The polyline of :func:`gripper_polyline` is projected with ``K`` and ``world_T_cam`` and
    scaled by ``scale`` (image size / the size ``K`` is for); white dots mark the fingertips.
    False (nothing drawn) when a point lies behind the camera.
    """
    segs = gripper_polyline(tcp, width).reshape(-1, 3)
    R, t = world_T_cam[:3, :3], world_T_cam[:3, 3]
    cam = (segs - t) @ R  # world -> camera (OpenCV axes)
    if not np.all(cam[:, 2] > 1e-3):
        return False
    px = (cam[:, :2] / cam[:, 2:]) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    px = (px * scale).reshape(-1, 2, 2)
    for a, b in px[:4]:
        cv2.line(image, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), colour, thickness,
                 cv2.LINE_AA)
    for a, _ in px[4:]:
        cv2.circle(image, tuple(np.round(a).astype(int)), thickness + 1, (255, 255, 255), -1, cv2.LINE_AA)
    return True


def _hex_bgr(colour: str) -> tuple[int, int, int]:
    c = colour.lstrip("#")
    r, g, b = (int(c[i:i + 2], 16) for i in (0, 2, 4))
    return b, g, r


def _colourise(depth: NDArray[np.floating]) -> NDArray[np.uint8]:
    valid = np.isfinite(depth) & (depth > 0)
    out = np.zeros((*depth.shape, 3), np.uint8)
    if valid.any():
        # At least 15 cm of range, anchored at the far end (the table): a frame of table alone
        # is one colour, not its sensor noise.
        lo, hi = np.percentile(depth[valid], [2, 98])
        lo = min(lo, hi - DEPTH_SPAN)
        scaled = np.clip((depth - lo) / (hi - lo), 0, 1)
        out = cv2.applyColorMap((255 * (1 - scaled)).astype(np.uint8), cv2.COLORMAP_JET)
        out[~valid] = 0
    return out


def attempt_thumbnail(rgb: NDArray[np.uint8], depth: NDArray[np.floating], K: NDArray[np.float64],
                      world_T_cam: NDArray[np.float64], outcome: str,
                      tcp: NDArray[np.float64] | None = None, width: float = 0.0) -> bytes:
    """The attempt's 320 × 120 JPEG (bytes); ``tcp``/``width``: the executed grasp, if any."""
    h, w = depth.shape
    # Downscale first (area-averaged colour; nearest depth, so invalid pixels stay 0), then
    # colour: a few ms per attempt.
    small_rgb = cv2.resize(np.ascontiguousarray(rgb), SIZE, interpolation=cv2.INTER_AREA)
    small_depth = cv2.resize(np.asarray(depth, np.float32), SIZE, interpolation=cv2.INTER_NEAREST)
    panels = [cv2.cvtColor(small_rgb, cv2.COLOR_RGB2BGR), _colourise(small_depth)]
    colour = _hex_bgr(OUTCOME_COLOURS.get(outcome, "#333333"))
    if tcp is not None:
        for panel in panels:
            draw_gripper(panel, np.asarray(tcp, float), width, K, world_T_cam, colour, SIZE[0] / w)
    for panel in panels:
        cv2.rectangle(panel, (0, 0), (SIZE[0] - 1, SIZE[1] - 1), colour, 3)
    ok, buf = cv2.imencode(".jpg", np.hstack(panels), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    assert ok
    return buf.tobytes()
