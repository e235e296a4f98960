"""Training / test views of a simbench dataset for the depth network.

A view's input is its ``rgb`` and its camera (``K``, ``world_T_cam``, the scene's table
height); its target is ``depth_clean``, the true first-surface depth with glass included
(docs/dataset.md) — not the sensor's noisy ``depth``, which misses glass. Both are shrunk
by the network's ``downsample`` factor (RGB by block averaging, ``cv2.INTER_AREA``; target by
:func:`~simbench.detectors.monodepth.geometry.block_mean_depth`). Only complete scenes (those with a
``scene.json``) are used, so a dataset still being generated can be trained on.

Batches are random crops with random horizontal flips, a pure function of ``(seed, step)``
(:meth:`CropSampler.batch`), so a resumed run sees the batches an uninterrupted one would.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from simbench.dataset.storage import decode_depth, encode_depth, scene_dir
from simbench.detectors.monodepth.geometry import (
    block_mean_depth,
    camera_height,
    plane_prior,
    scale_intrinsics,
    shrink_rgb,
)
from simbench.detectors.monodepth.net import normalise_inputs

__all__ = ["CropSampler", "TrainView", "ViewRef", "load_train_view", "split_views"]

TARGET_MAX_M = 2.0  # no target beyond: the horizon, where nothing is graspable


@dataclass(frozen=True)
class ViewRef:
    """One view file of a split, with its scene's table height and object materials."""

    track: str
    scene: int
    path: Path
    table_z: float
    materials: tuple[str, ...]  # material kind of scene object i (segmentation value i)


def split_views(data_dir: Path, split: str, tracks: tuple[str, ...] | None = None) -> list[ViewRef]:
    """Views of the complete scenes of ``split`` (train/test/all) in ``data_dir``.

    Raises ValueError when the folder is not a dataset, the split is unknown, or no
    complete scene of the split exists yet.
    """
    data_dir = Path(data_dir)
    split_file = data_dir / "split.json"
    if not (data_dir / "meta.json").is_file() or not split_file.is_file():
        raise ValueError(f"{data_dir} is not a simbench dataset (no meta.json/split.json)")
    spec = json.loads(split_file.read_text())
    if split not in ("train", "test", "all"):
        raise ValueError(f"split must be train, test or all, got {split!r}")
    refs: list[ViewRef] = []
    for track in tracks or tuple(k for k in spec if k != "rule"):
        if track not in spec:
            raise ValueError(f"track {track!r} not in {split_file}")
        scenes = spec[track]["train"] + spec[track]["test"] if split == "all" else spec[track][split]
        for scene in scenes:
            sd = scene_dir(data_dir, track, int(scene))
            if not (sd / "scene.json").is_file():
                continue  # not generated (yet)
            info = json.loads((sd / "scene.json").read_text())
            mats = {int(o["index"]): str(o["material"]) for o in info["objects"]}
            materials = tuple(mats.get(i, "general") for i in range(max(mats, default=-1) + 1))
            for path in sorted(sd.glob("view_*.npz")):
                refs.append(ViewRef(track, int(scene), path, float(info["table_height"]), materials))
    if not refs:
        raise ValueError(f"{data_dir} has no complete scene in split {split!r} yet")
    return refs


@dataclass(frozen=True)
class TrainView:
    """A view at network resolution: RGB, true depth (uint16, 0.1 mm), shrunk camera."""

    rgb: NDArray[np.uint8]         # (h, w, 3)
    target: NDArray[np.uint16]     # (h, w), 0 = no target
    K: NDArray[np.float64]         # intrinsics of the shrunk image
    world_T_cam: NDArray[np.float64]
    table_z: float


def load_train_view(ref: ViewRef, downsample: int) -> TrainView:
    """Read ``ref``'s ``rgb``, ``depth_clean`` and camera and shrink them to the network resolution.

    Only those arrays are decompressed (``read_view`` would decode all, normals included:
    twice the time); depth is decoded by the format's own ``decode_depth``.
    """
    with np.load(ref.path) as z:
        v = {k: z[k] for k in ("rgb", "depth_clean", "K", "world_T_cam")}
    v["depth_clean"] = decode_depth(v["depth_clean"])
    target = block_mean_depth(v["depth_clean"], downsample)
    target[target > TARGET_MAX_M] = 0.0
    return TrainView(shrink_rgb(v["rgb"], downsample), encode_depth(target),
                     scale_intrinsics(v["K"], downsample), np.asarray(v["world_T_cam"]), ref.table_z)


class CropSampler:
    """Seeded random crops (with horizontal flips) of in-memory :class:`TrainView` s."""

    def __init__(self, views: list[TrainView], crop_hw: tuple[int, int], seed: int,
                 multiple: int = 1) -> None:
        """``multiple``: the network pads its input to a multiple of this (``DepthNet.multiple``).

        A crop must be padded exactly as the whole frame is at inference (same remainder
        modulo ``multiple`` in both directions): a network trained on crops padded by 16 rows
        and read on a frame padded by 8 learns the padding and reads the frame's last rows
        as an object 14 cm tall (measured, 80 × 112 crops of 120 × 160 frames).
        """
        if not views:
            raise ValueError("no training views")
        self.views, self.seed = views, seed
        h, w = views[0].rgb.shape[:2]
        self.crop_hw = (min(crop_hw[0], h), min(crop_hw[1], w))
        if (self.crop_hw[0] - h) % multiple or (self.crop_hw[1] - w) % multiple:
            raise ValueError(
                f"a {self.crop_hw[0]}x{self.crop_hw[1]} crop is padded differently from the {h}x{w} frame "
                f"(the network pads to a multiple of {multiple}): use a crop whose sides differ from the "
                f"frame's by multiples of {multiple}, or the whole frame")

    def batch(self, step: int, batch_size: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``(x (B, 5, ch, cw), target (B, 1, ch, cw) metres)`` of 1-based ``step``."""
        rng = np.random.default_rng([self.seed, step])
        ch, cw = self.crop_hw
        xs, ts = [], []
        for _ in range(batch_size):
            v = self.views[int(rng.integers(len(self.views)))]
            h, w = v.rgb.shape[:2]
            r0, c0 = int(rng.integers(h - ch + 1)), int(rng.integers(w - cw + 1))
            K = v.K.copy()
            K[0, 2] -= c0
            K[1, 2] -= r0
            d_plane, hit = plane_prior(K, v.world_T_cam, ch, cw, v.table_z)
            rgb = v.rgb[r0:r0 + ch, c0:c0 + cw]
            tgt = decode_depth(v.target[r0:r0 + ch, c0:c0 + cw])
            x = normalise_inputs(torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None],
                                 torch.from_numpy(d_plane)[None, None], torch.from_numpy(hit)[None, None],
                                 torch.tensor([camera_height(v.world_T_cam, v.table_z)]))
            t = torch.from_numpy(tgt)[None, None]
            if rng.random() < 0.5:  # mirrored scene: every channel flips together
                x, t = x.flip(-1), t.flip(-1)
            xs.append(x)
            ts.append(t)
        return torch.cat(xs), torch.cat(ts)
