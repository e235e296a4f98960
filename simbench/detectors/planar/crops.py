"""Network inputs from a wrist frame: centre square crop + resize, depth inpainting, normalisation.

**Crop.** The largest centred square of the image (480 × 480 of a 640 × 480 frame) resized to
the network's size — 300 (GG-CNN) or 224 (GR-ConvNet). This is the AAU handover thesis's
choice (§4.2.3) for GraspNet images ("to maximize the preserved data, a 720x720 pixels square is cropped … then
resized to 300x300 or 224x224"); the original GG-CNN cropped 300 × 300 pixels without
resizing, which at 640 × 480 would cut away most of a cluttered table. A crop pixel
``(u', v')`` is the image point ``(x0 + u'/s, y0 + v'/s)`` with ``s = size / side``
(pixel-centre convention of ``cv2.resize``: ``x = x0 + (u' + ½)/s − ½``).

**Depth.** Invalid pixels (0, non-finite) are filled with ``cv2.inpaint`` (Navier–Stokes,
radius 1), as GG-CNN's ``inpaint`` does, after nearest-neighbour resizing so that holes stay
holes. The network sees ``clip(d − mean d, −1, 1)`` (GG-CNN's depth normalisation); the
inpainted metric depth is kept for back-projection.

**RGB** (GR-ConvNet): ``rgb/255 − mean`` over the crop (GR-ConvNet's ``normalise``).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["Crop", "centre_crop", "inpaint_depth", "depth_input", "rgb_input"]

F32 = NDArray[np.float32]


@dataclass(frozen=True)
class Crop:
    """A square crop: top-left ``(x0, y0)`` and side ``side`` in image pixels, output ``size``."""

    x0: int
    y0: int
    side: int
    size: int

    @property
    def scale(self) -> float:
        """Output pixels per image pixel, ``s = size / side``."""
        return self.size / self.side

    def to_image(self, u: NDArray[np.floating], v: NDArray[np.floating]) -> tuple[F32, F32]:
        """Crop pixel coordinates → image pixel coordinates (cv2.resize pixel centres)."""
        s = self.scale
        return (self.x0 + (np.asarray(u) + 0.5) / s - 0.5,
                self.y0 + (np.asarray(v) + 0.5) / s - 0.5)

    def to_crop(self, u: NDArray[np.floating], v: NDArray[np.floating]) -> tuple[F32, F32]:
        """Image pixel coordinates → crop pixel coordinates (inverse of :meth:`to_image`)."""
        s = self.scale
        return ((np.asarray(u) - self.x0 + 0.5) * s - 0.5,
                (np.asarray(v) - self.y0 + 0.5) * s - 0.5)

    def apply(self, img: NDArray[np.generic], interpolation: int) -> NDArray[np.generic]:
        """Cut the square out of ``img`` (H, W[, C]) and resize it to ``size × size``."""
        sq = img[self.y0:self.y0 + self.side, self.x0:self.x0 + self.side]
        return cv2.resize(sq, (self.size, self.size), interpolation=interpolation)


def centre_crop(height: int, width: int, size: int) -> Crop:
    """The largest centred square of an ``height × width`` image, resized to ``size``."""
    side = min(height, width)
    return Crop((width - side) // 2, (height - side) // 2, side, size)


def inpaint_depth(depth: NDArray[np.floating]) -> F32:
    """Fill invalid pixels (≤ 0 or non-finite) by Navier–Stokes inpainting (cv2, radius 1).

    Depth is scaled to [0, 1] by its maximum before inpainting and back after (as GG-CNN),
    with a 1-pixel reflected border so holes at the edge are filled too. All-invalid → zeros.
    """
    d = np.nan_to_num(np.asarray(depth, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    d[d < 0] = 0
    scale = float(d.max())
    if scale <= 0:
        return np.zeros_like(d)
    if not (d == 0).any():
        return d
    b = cv2.copyMakeBorder(d / scale, 1, 1, 1, 1, cv2.BORDER_DEFAULT)
    mask = (b == 0).astype(np.uint8)
    filled = cv2.inpaint(b, mask, 1, cv2.INPAINT_NS)
    return (filled[1:-1, 1:-1] * scale).astype(np.float32)


def depth_input(depth: NDArray[np.floating], crop: Crop) -> tuple[F32, F32]:
    """(normalised network depth (S, S), inpainted metric depth (S, S)) of ``depth`` (H, W)."""
    small = crop.apply(np.asarray(depth, dtype=np.float32), cv2.INTER_NEAREST)
    metric = inpaint_depth(small)
    valid = metric > 0
    mean = float(metric[valid].mean()) if valid.any() else 0.0
    return np.clip(metric - mean, -1.0, 1.0).astype(np.float32), metric


def rgb_input(rgb: NDArray[np.uint8], crop: Crop) -> F32:
    """(3, S, S) float32: ``rgb/255`` of the crop minus its mean (GR-ConvNet normalisation)."""
    small = crop.apply(np.asarray(rgb), cv2.INTER_AREA).astype(np.float32) / 255.0
    return np.ascontiguousarray((small - small.mean()).transpose(2, 0, 1))
