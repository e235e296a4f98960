"""Active-stereo noise of a RealSense D435-like sensor on opaque, diffuse surfaces.

The sensor matches a left and a right IR image (baseline ``b`` along the image x axis, depth
in the left imager's frame). With ``f`` the focal length in pixels, disparity and depth are

    d = f b / z,    σ_z = z² σ_d / (f b)

where ``σ_d`` is the matcher's sub-pixel RMS (D400 Series datasheet, "depth RMS error" formula:
RMS = distance² · subpixel / (focal length · baseline), subpixel ≈ 0.08 px; docs/robot.md).

Effects, applied in this order to the geometry the sensor sees:

1. flying pixels: at depth discontinuities a fraction of edge pixels report a mix
   ``z_near + α (z_far − z_near)``, α ~ U(0, 1) (matching windows straddle the edge);
2. disparity noise: ``d + σ_d n`` with ``n`` a unit Gaussian field correlated over
   ``noise_corr_px`` (the block-matching window), then quantised to ``disparity_step_px``
   and converted back, and the depth rounded to ``depth_unit_m``;
3. stereo shadows: a pixel seen by the left imager but occluded for the right one has no
   match. In the right image a left pixel ``u`` lands at ``r(u) = u − d(u)``; it is
   occluded when a pixel further right lands further left, ``min_{u' > u} r(u') < r(u)``.
   The band sits left of each foreground edge and is ``f b (1/z_near − 1/z_far)`` px wide;
4. range limits (``min_range_m``: D435 min-Z at 640×480, docs/robot.md) and dropout speckle.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.sensing.noise_common import params_from_dict, smooth_field

__all__ = [
    "D435Params",
    "apply_d435",
    "axial_rms",
    "edge_band",
    "left_band_mask",
    "stereo_shadow_mask",
]


@dataclass(frozen=True)
class D435Params:
    """Parameters of :func:`apply_d435` (suite table ``[noise.d435]``)."""

    baseline_m: float = 0.050  # D435 stereo baseline, datasheet (docs/robot.md)
    subpixel_px: float = 0.08  # RMS disparity error, datasheet depth-RMS formula
    noise_corr_px: float = 1.0  # correlation of the disparity error (assumed ~ matching window)
    # Disparity resolution: assumed 1/32 px (5 fractional bits); its RMS step/√12 ≈ 0.009 px
    # is an order below subpixel_px.
    disparity_step_px: float = 1.0 / 32.0
    depth_unit_m: float = 0.001  # z16 output in 1 mm units (librealsense default depth scale)
    min_range_m: float = 0.17  # min-Z at 640×480 (docs/robot.md)
    max_range_m: float = 10.0  # datasheet "up to 10 m"; beyond it nothing is reported
    stereo_shadows: bool = True
    # Pixels with no right-image view at all (left border band, width f·b/z). Off by default:
    # detectors get depth aligned to the colour view, which the wider depth FOV covers.
    invalid_left_band: bool = False
    flying_fraction: float = 0.3  # share of edge pixels that fly (assumed)
    edge_threshold_m: float = 0.015  # 3×3 depth range that counts as a discontinuity
    dropout_fraction: float = 0.002  # isolated invalid pixels (assumed)

    def __post_init__(self) -> None:
        for name in ("baseline_m", "depth_unit_m", "max_range_m", "edge_threshold_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("subpixel_px", "noise_corr_px", "disparity_step_px", "min_range_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("flying_fraction", "dropout_fraction"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> D435Params:
        return params_from_dict(cls, d, "noise.d435")


def axial_rms(z: NDArray[np.floating] | float, fx: float, p: D435Params) -> NDArray[np.float64]:
    """Expected depth RMS ``z² σ_d / (f b)`` in metres at depth ``z``."""
    return np.asarray(z, dtype=np.float64) ** 2 * p.subpixel_px / (fx * p.baseline_m)


def edge_band(depth: NDArray[np.floating], threshold_m: float
              ) -> tuple[NDArray[np.bool_], NDArray[np.float32], NDArray[np.float32]]:
    """Pixels whose valid 3×3 neighbourhood spans more than ``threshold_m`` in depth.

    Returns the mask and the neighbourhood min and max depth (invalid neighbours ignored).
    """
    z = np.asarray(depth, dtype=np.float32)
    valid = z > 0
    kernel = np.ones((3, 3), np.uint8)
    zmin = cv2.erode(np.where(valid, z, np.float32(np.inf)), kernel, borderType=cv2.BORDER_REPLICATE)
    zmax = cv2.dilate(np.where(valid, z, np.float32(0)), kernel, borderType=cv2.BORDER_REPLICATE)
    return valid & (zmax - zmin > threshold_m), zmin, zmax


def _right_columns(depth: NDArray[np.floating], fx: float, baseline_m: float) -> NDArray[np.float64]:
    z = np.asarray(depth, dtype=np.float64)
    disp = np.where(z > 0, fx * baseline_m / np.where(z > 0, z, 1.0), 0.0)
    return np.arange(z.shape[1], dtype=np.float64)[None, :] - disp


def stereo_shadow_mask(depth: NDArray[np.floating], fx: float, baseline_m: float) -> NDArray[np.bool_]:
    """Left-imager pixels occluded for the right imager (the stereo shadow).

    Right image column of left pixel u: ``r(u) = u − f b / z(u)``; occluded iff
    ``min_{u' > u} r(u') < r(u)`` (row-wise reverse cumulative minimum). Invalid pixels
    (z = 0, "at infinity") have r(u) = u and occlude nothing.
    """
    z = np.asarray(depth)
    r = _right_columns(z, fx, baseline_m)
    # Reverse cumulative minimum over columns strictly to the right of u.
    rev_min = np.minimum.accumulate(r[:, ::-1], axis=1)[:, ::-1]
    right_min = np.concatenate([rev_min[:, 1:], np.full((z.shape[0], 1), np.inf)], axis=1)
    return (right_min < r - 1e-6) & (z > 0)


def left_band_mask(depth: NDArray[np.floating], fx: float, baseline_m: float) -> NDArray[np.bool_]:
    """Pixels whose match would fall left of the right image, ``r(u) = u − f b / z < −½``."""
    z = np.asarray(depth)
    return (_right_columns(z, fx, baseline_m) < -0.5) & (z > 0)


def apply_d435(depth: NDArray[np.floating], fx: float, p: D435Params, rng: np.random.Generator,
               mask: NDArray[np.bool_] | None = None) -> NDArray[np.float32]:
    """Noisy float32 depth (0 = invalid) from the depth the sensor sees.

    ``mask`` limits the effects to some pixels (others are returned unchanged); shadows and
    edges are still computed from the whole image. Draws a fixed amount from ``rng`` per
    image size, so results depend only on the rng state, the inputs and ``p``.
    """
    z = np.asarray(depth, dtype=np.float32)
    shape = z.shape
    where = np.ones(shape, bool) if mask is None else np.asarray(mask, bool)
    valid = z > 0

    # Random draws first, all full-image, for a fixed rng consumption.
    fly_pick = rng.random(shape) < p.flying_fraction
    fly_alpha = rng.random(shape, dtype=np.float32)
    n = smooth_field(shape, p.noise_corr_px, rng)
    dropout = rng.random(shape) < p.dropout_fraction

    # 1. Flying pixels.
    edges, zmin, zmax = edge_band(z, p.edge_threshold_m)
    fly = edges & fly_pick
    seen = z.copy()
    seen[fly] = zmin[fly] + fly_alpha[fly] * (zmax[fly] - zmin[fly])

    # 2. Disparity noise, disparity quantisation, depth units.
    fb = fx * p.baseline_m
    disp = np.where(valid, fb / np.where(valid, seen, 1.0), 0.0)
    disp = disp + p.subpixel_px * n
    if p.disparity_step_px > 0:
        disp = np.round(disp / p.disparity_step_px) * p.disparity_step_px
    ok = valid & (disp > 0)
    noisy = np.where(ok, fb / np.where(ok, disp, 1.0), 0.0)
    noisy = np.round(noisy / p.depth_unit_m) * p.depth_unit_m

    # 3. Stereo shadows (from the geometry, not the noise); 4. range and dropout.
    bad = ~ok | dropout | (noisy < p.min_range_m) | (noisy > p.max_range_m)
    if p.stereo_shadows:
        bad |= stereo_shadow_mask(z, fx, p.baseline_m)
    if p.invalid_left_band:
        bad |= left_band_mask(z, fx, p.baseline_m)
    noisy = np.where(bad, 0.0, noisy).astype(np.float32)
    return np.where(where, noisy, z).astype(np.float32)
