"""What a structured-light/stereo depth sensor reports on transparent objects.

Glass and clear plastic neither scatter the IR pattern nor give the matcher texture: most
pixels on them are missing or report the surface *behind* the object, and valid surface
depth survives mainly near silhouettes and highlights (ClearGrasp, Sajjan et al. ICRA 2020;
TransCG, Fang et al. RA-L 2022; DREDS, Dai et al. ECCV 2022). The model reproduces those
qualitative findings; the default fractions are our estimate, not numbers from the papers.

Per transparent object ``O`` with pixel set ``M``, three outcomes in spatially coherent blobs:

- *surface* (share ``surface_fraction``): the pixels with the highest score
  ``s = A + w_e exp(−dist/ℓ_e) + w_h ĥ``, where ``A`` is a smooth unit Gaussian field
  (:func:`smooth_field`), ``dist`` the distance to the silhouette in pixels and ``ĥ`` the
  standardised RGB luminance over ``M`` (highlights); depth = true surface + correlated
  Gaussian noise of RMS ``surface_noise_m``;
- *hole* and *background* split the rest by ranking a second smooth field ``B``: the lowest
  ``hole_fraction / (hole_fraction + background_fraction)`` of it are holes (0), the others
  take the background depth (transparent visuals hidden). A background of 0 stays a hole.

Shares are exact per object (quantile thresholds). The d435 opaque model is applied on top
by :mod:`simbench.sensing.depth_noise`.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.sensing.noise_common import mask_bbox, params_from_dict, smooth_field

__all__ = ["TransparentParams", "transparent_depth"]


@dataclass(frozen=True)
class TransparentParams:
    """Parameters of :func:`transparent_depth` (suite table ``[noise.transparent]``)."""

    background_fraction: float = 0.45  # sees through to the table / objects behind
    hole_fraction: float = 0.35  # no depth
    surface_fraction: float = 0.20  # valid but noisy surface depth, near edges/highlights
    blob_sigmas_px: tuple[float, ...] = (3.0, 12.0)  # blob scales: a few to tens of pixels
    edge_scale_px: float = 4.0  # ℓ_e, decay of the silhouette preference for surface pixels
    edge_weight: float = 1.0  # w_e
    highlight_weight: float = 0.5  # w_h
    surface_noise_m: float = 0.004  # RMS error of the surviving surface depth (assumed)
    surface_noise_corr_px: float = 3.0

    def __post_init__(self) -> None:
        fr = (self.background_fraction, self.hole_fraction, self.surface_fraction)
        if min(fr) < 0 or abs(sum(fr) - 1.0) > 1e-6:
            raise ValueError("background_fraction, hole_fraction and surface_fraction must be "
                             f">= 0 and sum to 1, got {fr}")
        if not self.blob_sigmas_px or min(self.blob_sigmas_px) < 0:
            raise ValueError(f"blob_sigmas_px must be non-empty and >= 0, got {self.blob_sigmas_px}")
        for name in ("edge_scale_px",):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("surface_noise_m", "surface_noise_corr_px"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> TransparentParams:
        return params_from_dict(cls, d, "noise.transparent")


def _standardise(x: NDArray[np.floating]) -> NDArray[np.float64]:
    x = np.asarray(x, dtype=np.float64)
    std = x.std()
    return (x - x.mean()) / std if std > 1e-9 else np.zeros_like(x)


def _top_share(x: NDArray[np.floating], share: float) -> NDArray[np.bool_]:
    """Mask of the ``share`` of entries of ``x`` with the largest values (quantile cut)."""
    if share <= 0 or x.size == 0:
        return np.zeros(x.shape, bool)
    if share >= 1:
        return np.ones(x.shape, bool)
    return x >= np.quantile(x, 1.0 - share)


def transparent_depth(clean: NDArray[np.floating], background: NDArray[np.floating],
                      segmentation: NDArray[np.integer], object_ids: Sequence[int],
                      rgb: NDArray[np.uint8] | None, p: TransparentParams,
                      rng: np.random.Generator) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Apparent depth and hole mask on the pixels of the transparent objects ``object_ids``.

    Outside those objects the returned depth equals ``clean`` and the mask is False. The
    random fields are drawn on the objects' bounding box only.
    """
    z = np.asarray(clean, dtype=np.float32)
    seg = np.asarray(segmentation)
    out = z.copy()
    holes = np.zeros(z.shape, bool)
    box = mask_bbox(np.isin(seg, list(object_ids)) & (z > 0), pad=1)
    if box is None:
        return out, holes
    o, h = _transparent_box(z[box], np.asarray(background, dtype=np.float32)[box], seg[box],
                            object_ids, None if rgb is None else np.asarray(rgb)[box], p, rng)
    out[box], holes[box] = o, h
    return out, holes


def _transparent_box(z: NDArray[np.float32], bg: NDArray[np.float32], seg: NDArray[np.integer],
                     object_ids: Sequence[int], rgb: NDArray[np.uint8] | None,
                     p: TransparentParams, rng: np.random.Generator
                     ) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    shape = z.shape
    A = smooth_field(shape, p.blob_sigmas_px, rng)
    B = smooth_field(shape, p.blob_sigmas_px, rng)
    surf_noise = smooth_field(shape, p.surface_noise_corr_px, rng)
    lum = (None if rgb is None
           else cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY).astype(np.float64))

    out = z.copy()
    holes = np.zeros(shape, bool)
    split = p.hole_fraction / max(p.hole_fraction + p.background_fraction, 1e-12)
    for oid in object_ids:
        M = (seg == oid) & (z > 0)
        if not M.any():
            continue
        dist = cv2.distanceTransform(np.pad(M, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
        score = A[M] + p.edge_weight * np.exp(-dist[M] / p.edge_scale_px)
        if lum is not None:
            score = score + p.highlight_weight * _standardise(lum[M])
        surface = _top_share(score, p.surface_fraction)
        hole = np.zeros(score.shape, bool)
        hole[~surface] = ~_top_share(B[M][~surface], 1.0 - split)
        values = np.where(surface, z[M] + p.surface_noise_m * surf_noise[M], bg[M])
        hole |= ~surface & ~(bg[M] > 0)
        values[hole] = 0.0
        out[M] = values
        holes[M] = hole
    return out.astype(np.float32), holes
