"""Training samples for the planar nets: dataset views → (network input, GG-CNN target maps).

A sample is one view of the split's *complete* scenes (``scene.json`` exists) whose camera
looks steeply down: optical axis within ``max_view_tilt`` (default 40°) of straight down.
The dataset's cameras are 0–45° from vertical (elevation 45–90°, docs/dataset.md); the
benchmark's wrist camera looks down at the workspace, so the flattest views are left out.
Input: the view's **noisy** depth (what a detector gets), and for RGB-D its colour
(:mod:`simbench.detectors.planar.crops`); targets: :func:`~simbench.detectors.planar.rectangles.render_maps`
of the view's labels near the optical axis, visibility checked against the clean depth.

Samples are built once, on first use, and kept in memory as float16 (≈ 0.9 MB a view at 300²).
Augmentation (GG-CNN trained with random rotations and zooms; here the exact, interpolation-
free subset): horizontal and vertical flips. A flip mirrors the image, so θ → −θ:
``sin 2θ`` changes sign, ``cos 2θ`` and the width do not. Training may also cut a random
square window out of the (already normalised) input and its targets: both nets are fully
convolutional, so a window costs its share of the pixels and the net still runs on the
whole crop at test time.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from simbench.dataset.storage import read_view, view_labels
from simbench.detectors.planar.crops import centre_crop, depth_input, rgb_input
from simbench.detectors.planar.nets import NetConfig
from simbench.detectors.planar.rectangles import (
    JAW_M,
    MAX_TILT_DEG,
    planar_from_grasps,
    render_maps,
    view_tilt_deg,
)

__all__ = ["MAX_VIEW_TILT_DEG", "PlanarViewDataset", "list_views", "make_sample"]

MAX_VIEW_TILT_DEG = 40.0


def list_views(data_dir: Path, split: str, tracks: tuple[str, ...] | None = None) -> list[Path]:
    """View files of the ``split`` scenes that are complete, sorted (track, scene, view)."""
    data_dir = Path(data_dir)
    split_file = data_dir / "split.json"
    if not split_file.is_file():
        raise ValueError(f"{data_dir} has no split.json (not a simbench dataset)")
    spl = json.loads(split_file.read_text())
    out: list[Path] = []
    for track in sorted(k for k in spl if isinstance(spl[k], dict)):
        if tracks is not None and track not in tracks:
            continue
        for scene in spl[track].get(split, []):
            d = data_dir / track / f"scene_{int(scene):04d}"
            if (d / "scene.json").is_file():
                out.extend(sorted(d.glob("view_*.npz")))
    return out


def make_sample(view: dict[str, NDArray[np.generic]], labels_world: NDArray[np.float64],
                cfg: NetConfig) -> tuple[NDArray[np.float32], NDArray[np.float32], int]:
    """(input (C, S, S), targets (4, S, S), number of planar labels) of one decoded view."""
    h, w = view["depth"].shape
    crop = centre_crop(h, w, cfg.size)
    d_in, _ = depth_input(view["depth"], crop)
    x = d_in[None] if cfg.in_channels == 1 else np.concatenate(
        [d_in[None], rgb_input(view["rgb"], crop)])
    planar = planar_from_grasps(view_labels(labels_world, view), view["K"],
                                view["depth_clean"], MAX_TILT_DEG)
    fx = float(view["K"][0, 0])
    jaw = JAW_M * fx / planar.z * crop.scale
    maps = render_maps(planar.in_crop(crop), cfg.size, jaw)
    return x.astype(np.float32), maps.stack(), len(planar)


@dataclass
class _Cached:
    x: NDArray[np.float16]
    y: NDArray[np.float16]


class PlanarViewDataset:
    """The steep views of a split as network samples, built lazily and cached in memory."""

    def __init__(self, data_dir: Path, split: str, cfg: NetConfig,
                 max_view_tilt: float = MAX_VIEW_TILT_DEG) -> None:
        self.cfg = cfg
        self.paths: list[Path] = []
        for p in list_views(Path(data_dir), split):
            with np.load(p) as z:
                T = z["world_T_cam"]
            if view_tilt_deg(T) <= max_view_tilt:
                self.paths.append(p)
        if not self.paths:
            raise ValueError(f"no complete {split!r} views within {max_view_tilt}° of vertical "
                             f"in {data_dir}")
        self._cache: dict[int, _Cached] = {}
        self._labels: dict[Path, NDArray[np.float64]] = {}
        self.n_labels: dict[int, int] = {}

    def __len__(self) -> int:
        return len(self.paths)

    def _load(self, i: int) -> _Cached:
        if i not in self._cache:
            p = self.paths[i]
            if p.parent not in self._labels:
                self._labels = {p.parent: np.load(p.parent / "labels.npy")}  # one scene at a time
            x, y, n = make_sample(read_view(p), self._labels[p.parent], self.cfg)
            self._cache[i] = _Cached(x.astype(np.float16), y.astype(np.float16))
            self.n_labels[i] = n
        return self._cache[i]

    def get(self, i: int, flip_code: int = 0,
            window: tuple[int, int, int] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Sample ``i`` flipped by ``flip_code`` (bit 0: horizontal, bit 1: vertical), cut to
        ``window = (row, col, side)`` of the full input when given (before the flips)."""
        c = self._load(i)
        x, y = c.x, c.y
        if window is not None:
            r, col, side = window
            x, y = x[:, r:r + side, col:col + side], y[:, r:r + side, col:col + side]
        x, y = x.astype(np.float32), y.astype(np.float32)
        sign = 1.0
        if flip_code & 1:
            x, y, sign = x[:, :, ::-1], y[:, :, ::-1], -sign
        if flip_code & 2:
            x, y, sign = x[:, ::-1, :], y[:, ::-1, :], -sign
        y = np.ascontiguousarray(y)
        y[2] *= sign                                      # sin 2θ → −sin 2θ per flip
        return torch.from_numpy(np.ascontiguousarray(x)), torch.from_numpy(y)
