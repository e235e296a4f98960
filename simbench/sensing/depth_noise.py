"""Depth noise by material: which model each pixel gets, and the combined, seeded result.

Models (docs/conventions.md): ``none`` (clean depth), ``d435`` (opaque active stereo,
:mod:`noise_opaque`), ``transparent`` (:mod:`noise_transparent`, then d435 on what is valid),
``specular`` (:mod:`noise_specular` holes, then d435). Each pixel's model follows its object's
material kind (``general``, ``glossy``, ``transparent``); pixels of no object (table, bin,
robot) use the ``background`` entry.

Suite file layout (all tables optional; unknown keys are errors)::

    [noise.models]          # material kind -> model; "all" sets every entry first
    general = "d435"
    glossy = "specular"
    transparent = "transparent"
    background = "d435"
    [noise.d435]            # D435Params
    [noise.transparent]     # TransparentParams
    [noise.specular]        # SpecularParams
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from simbench.api.materials import MATERIAL_KINDS
from simbench.sensing.camera import RGBDFrame
from simbench.sensing.noise_common import child_rngs
from simbench.sensing.noise_opaque import D435Params, apply_d435
from simbench.sensing.noise_specular import SpecularParams, specular_holes
from simbench.sensing.noise_transparent import TransparentParams, transparent_depth

__all__ = ["MATERIAL_KINDS", "MODELS", "DepthNoise", "DepthNoiseConfig"]

MODELS = ("none", "d435", "transparent", "specular")
_SLOTS = MATERIAL_KINDS + ("background",)
_NONE, _D435, _TRANSPARENT, _SPECULAR = range(4)


def _realistic() -> dict[str, str]:
    return {"general": "d435", "glossy": "specular", "transparent": "transparent", "background": "d435"}


@dataclass(frozen=True)
class DepthNoiseConfig:
    """Model per material kind plus each model's parameters (defaults: realistic D435)."""

    models: Mapping[str, str] = field(default_factory=_realistic)
    d435: D435Params = field(default_factory=D435Params)
    transparent: TransparentParams = field(default_factory=TransparentParams)
    specular: SpecularParams = field(default_factory=SpecularParams)

    def __post_init__(self) -> None:
        models = dict(self.models)
        if set(models) != set(_SLOTS):
            raise ValueError(f"noise.models must give exactly {', '.join(_SLOTS)}; got {', '.join(models)}")
        for slot, name in models.items():
            if name not in MODELS:
                raise ValueError(f"noise.models.{slot}: unknown model {name!r}; known: {', '.join(MODELS)}")
        if models["background"] == "transparent":
            raise ValueError("noise.models.background: 'transparent' needs object pixels")
        object.__setattr__(self, "models", models)

    @classmethod
    def uniform(cls, model: str) -> DepthNoiseConfig:
        """Every pixel with the same model, e.g. ``uniform("none")`` for clean depth."""
        if model == "transparent":
            raise ValueError("the transparent model applies to object pixels only")
        return cls(models={s: model for s in _SLOTS})

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> DepthNoiseConfig:
        """From the suite's ``[noise]`` table (see the module docstring)."""
        d = dict(d or {})
        known = ("models", "d435", "transparent", "specular")
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise ValueError(f"noise: unknown table(s) {', '.join(unknown)}; known: {', '.join(known)}")
        raw = dict(d.get("models", {}))
        bad = sorted(set(raw) - set(_SLOTS) - {"all"})
        if bad:
            raise ValueError(f"noise.models: unknown key(s) {', '.join(bad)}; "
                             f"known: all, {', '.join(_SLOTS)}")
        models = {s: raw["all"] for s in _SLOTS} if "all" in raw else _realistic()
        models.update({k: v for k, v in raw.items() if k != "all"})
        return cls(models=models, d435=D435Params.from_dict(d.get("d435")),
                   transparent=TransparentParams.from_dict(d.get("transparent")),
                   specular=SpecularParams.from_dict(d.get("specular")))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (round-trips through :meth:`from_dict`), for manifests."""
        out = {k: dataclasses.asdict(getattr(self, k)) for k in ("d435", "transparent", "specular")}
        out["transparent"]["blob_sigmas_px"] = list(self.transparent.blob_sigmas_px)
        return {"models": dict(self.models), **out}


class DepthNoise:
    """Applies :class:`DepthNoiseConfig` to clean frames; same rng state -> same output."""

    def __init__(self, config: DepthNoiseConfig | Mapping[str, Any] | None = None) -> None:
        if config is None or isinstance(config, Mapping):
            config = DepthNoiseConfig.from_dict(config)
        self.config = config

    def pixel_models(self, segmentation: NDArray[np.integer],
                     object_kinds: Sequence[str]) -> NDArray[np.int8]:
        """(H, W) model code per pixel, indices into :data:`MODELS`."""
        seg = np.asarray(segmentation)
        for i, kind in enumerate(object_kinds):
            if kind not in MATERIAL_KINDS:
                raise ValueError(f"object {i}: unknown material kind {kind!r}; known: {', '.join(MATERIAL_KINDS)}")
        if seg.size and (seg.max() >= len(object_kinds) or seg.min() < -1):
            raise ValueError(f"segmentation has labels in [{seg.min()}, {seg.max()}] but only "
                             f"{len(object_kinds)} object kinds were given")
        m = self.config.models
        lut = np.array([MODELS.index(m["background"])] + [MODELS.index(m[k]) for k in object_kinds],
                       dtype=np.int8)
        return lut[seg + 1]

    def apply(self, frame: RGBDFrame, object_kinds: Sequence[str],
              rng: np.random.Generator) -> NDArray[np.float32]:
        """Noisy (H, W) float32 depth in metres, 0 = invalid, for the clean ``frame``."""
        cfg = self.config
        clean = np.asarray(frame.depth, dtype=np.float32)
        model = self.pixel_models(frame.segmentation, object_kinds)
        rng_transparent, rng_specular, rng_d435 = child_rngs(rng, 3)

        seen = clean.copy()  # what the stereo pair "sees" before sensor noise
        holes = np.zeros(clean.shape, bool)
        is_t = model == _TRANSPARENT
        if is_t.any():
            ids = [int(i) for i in np.unique(frame.segmentation[is_t])]
            t_depth, t_holes = transparent_depth(clean, frame.depth_background, frame.segmentation,
                                                 ids, frame.rgb, cfg.transparent, rng_transparent)
            seen[is_t] = t_depth[is_t]
            holes |= t_holes & is_t
        is_s = model == _SPECULAR
        if is_s.any():
            holes |= specular_holes(clean, frame.K, is_s, cfg.specular, rng_specular)

        noisy = apply_d435(seen, frame.intrinsics.fx, cfg.d435, rng_d435, mask=model != _NONE)
        noisy[holes] = 0.0
        return noisy
