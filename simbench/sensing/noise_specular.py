"""Holes on glossy surfaces where the IR emitter's specular highlight saturates the imagers.

The emitter sits beside the left imager (offset ``o`` along the image x axis), so the mirror
reflection of the emitter reaches the camera where the surface normal ``n`` is along the half
vector of the directions to the camera and to the emitter:

    h = normalise(−X/|X| + (o − X)/|o − X|),   θ = ∠(n, h)

(X: camera-frame surface point; for o ≈ 0 this is the angle between n and −ray). A pixel is
a hole with probability ramping linearly from 1 at ``θ ≤ θ₀ − s`` to 0 at ``θ ≥ θ₀ + s``,
decided against a smooth uniform field so that the hole edge is ragged but coherent.
Normals come from the clean depth (:func:`simbench.geometry.pointcloud.normals_from_depth`).
Angle and margin are assumed values (saturated blobs of a few degrees on polished parts,
as seen in D435 captures of glossy objects; ClearGrasp and DREDS describe the same failure).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from simbench.geometry.pointcloud import depth_to_points, normals_from_depth
from simbench.sensing.noise_common import mask_bbox, params_from_dict, smooth_uniform

__all__ = ["SpecularParams", "specular_angle_deg", "specular_holes"]


@dataclass(frozen=True)
class SpecularParams:
    """Parameters of :func:`specular_holes` (suite table ``[noise.specular]``)."""

    highlight_angle_deg: float = 10.0  # θ₀, assumed
    margin_deg: float = 4.0  # s, half-width of the random ramp, assumed
    blob_sigma_px: float = 2.0  # coherence of the ragged hole border
    # Emitter offset from the left (reference) imager along +x; the D435's projector sits
    # between its imagers (50 mm baseline), assumed at mid-baseline.
    projector_offset_m: float = 0.025
    normal_window_px: int = 2

    def __post_init__(self) -> None:
        if not 0 < self.highlight_angle_deg < 90:
            raise ValueError(f"highlight_angle_deg must be in (0, 90), got {self.highlight_angle_deg}")
        if self.margin_deg < 0 or self.blob_sigma_px < 0:
            raise ValueError("margin_deg and blob_sigma_px must be >= 0")
        if self.normal_window_px < 1:
            raise ValueError(f"normal_window_px must be >= 1, got {self.normal_window_px}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> SpecularParams:
        return params_from_dict(cls, d, "noise.specular")


def specular_angle_deg(depth: NDArray[np.floating], K: NDArray[np.floating],
                       p: SpecularParams) -> NDArray[np.float64]:
    """(H, W) angle θ between the normal and the half vector, degrees; NaN without a normal."""
    X = depth_to_points(depth, K)
    n = normals_from_depth(depth, K, window=p.normal_window_px)
    to_cam = -X / np.maximum(np.linalg.norm(X, axis=-1, keepdims=True), 1e-12)
    to_proj = np.array([p.projector_offset_m, 0.0, 0.0]) - X
    to_proj /= np.maximum(np.linalg.norm(to_proj, axis=-1, keepdims=True), 1e-12)
    h = to_cam + to_proj
    h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-12)
    cos = np.clip(np.einsum("hwc,hwc->hw", n, h), -1.0, 1.0)
    has_normal = np.any(n != 0, axis=-1)
    return np.where(has_normal, np.degrees(np.arccos(cos)), np.nan)


def specular_holes(depth: NDArray[np.floating], K: NDArray[np.floating], glossy: NDArray[np.bool_],
                   p: SpecularParams, rng: np.random.Generator) -> NDArray[np.bool_]:
    """Hole mask on the ``glossy`` pixels of the clean ``depth``.

    Computed on the bounding box of ``glossy`` (grown by the normal stencil), with the
    principal point shifted accordingly; identical to the full-image result.
    """
    glossy = np.asarray(glossy, bool)
    holes = np.zeros(glossy.shape, bool)
    box = mask_bbox(glossy, pad=p.normal_window_px + 1)
    if box is None:
        return holes
    rows, cols = box
    Kc = np.array(K, dtype=np.float64)
    Kc[0, 2] -= cols.start
    Kc[1, 2] -= rows.start
    holes[box] = _holes(np.asarray(depth)[box], Kc, glossy[box], p, rng)
    return holes


def _holes(depth: NDArray[np.floating], K: NDArray[np.float64], glossy: NDArray[np.bool_],
           p: SpecularParams, rng: np.random.Generator) -> NDArray[np.bool_]:
    u = smooth_uniform(np.shape(depth), p.blob_sigma_px, rng)
    theta = specular_angle_deg(depth, K, p)
    if p.margin_deg > 0:
        prob = np.clip((p.highlight_angle_deg + p.margin_deg - theta) / (2 * p.margin_deg), 0, 1)
    else:
        prob = (theta <= p.highlight_angle_deg).astype(np.float64)
    prob = np.nan_to_num(prob, nan=0.0)
    return glossy & (u < prob)
