"""Shared pieces of the depth-noise models: strict parameter loading and smooth random fields."""
from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

__all__ = ["child_rngs", "mask_bbox", "params_from_dict", "smooth_field", "smooth_uniform"]

P = TypeVar("P")


def params_from_dict(cls: type[P], d: Mapping[str, Any] | None, where: str = "") -> P:
    """Build the parameter dataclass ``cls`` from a (TOML) table, rejecting unknown keys.

    Types are checked per field (ints are accepted for floats, lists become tuples); value
    ranges are checked by ``cls.__post_init__``.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    name = where or cls.__name__
    d = dict(d or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ValueError(f"{name}: unknown parameter(s) {', '.join(unknown)}; "
                         f"known: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    kwargs = {key: _coerce(value, hints[key], f"{name}.{key}") for key, value in d.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: {exc}") from None


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Check ``value`` against a field type (float, int, bool, str, tuple[float, ...])."""
    if hint is float:
        if not _is_number(value):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true or false, got {value!r}")
        return value
    if typing.get_origin(hint) is tuple:
        if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
            raise ValueError(f"{where}: expected a list of numbers, got {value!r}")
        return tuple(float(v) for v in value)
    return value


def child_rngs(rng: np.random.Generator, n: int) -> list[np.random.Generator]:
    """``n`` independent generators seeded from ``rng`` (always consumes one draw of n ints).

    Each noise component gets its own stream, so adding pixels of one material never
    changes the random numbers another component sees.
    """
    seeds = rng.integers(0, 2**63 - 1, size=n, dtype=np.int64)
    return [np.random.default_rng(int(s)) for s in seeds]


def smooth_field(shape: tuple[int, int], sigmas_px: float | tuple[float, ...],
                 rng: np.random.Generator) -> NDArray[np.float32]:
    """Spatially correlated Gaussian field with zero mean and unit variance per pixel.

    White noise filtered by a normalised Gaussian kernel ``k`` of standard deviation ``σ``
    pixels (blobs about 2σ–3σ across). Filtering unit white noise gives variance ``Σ k²``,
    so the result is divided by ``sqrt(Σ k²)`` (= Σ k₁² for the separable kernel ``k₁ ⊗ k₁``),
    an analytic normalisation that holds on any crop. Several scales are summed and divided
    by ``sqrt(n)``. ``σ = 0`` is white noise.
    """
    sigmas = (float(sigmas_px),) if np.isscalar(sigmas_px) else tuple(map(float, sigmas_px))  # type: ignore[arg-type]
    total = np.zeros(shape, np.float32)
    for sigma in sigmas:
        f = rng.standard_normal(shape, dtype=np.float32)
        if sigma > 0:
            k1 = cv2.getGaussianKernel(2 * int(np.ceil(3.0 * sigma)) + 1, sigma, cv2.CV_32F)
            f = cv2.sepFilter2D(f, -1, k1, k1, borderType=cv2.BORDER_REFLECT)
            f /= float(np.sum(k1.astype(np.float64) ** 2))
        total += f
    return total / np.float32(np.sqrt(len(sigmas)))


def smooth_uniform(shape: tuple[int, int], sigmas_px: float | tuple[float, ...],
                   rng: np.random.Generator) -> NDArray[np.float64]:
    """Smooth field with uniform(0, 1) marginals: ``Φ(g)`` of a :func:`smooth_field` ``g``."""
    return ndtr(smooth_field(shape, sigmas_px, rng).astype(np.float64))


def mask_bbox(mask: NDArray[np.bool_], pad: int = 0) -> tuple[slice, slice] | None:
    """Row and column slices of the bounding box of ``mask`` grown by ``pad`` (None if empty)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    h, w = mask.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)))
