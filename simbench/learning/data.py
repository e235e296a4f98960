"""``torch.utils.data.Dataset`` over a simbench grasp dataset (docs/dataset.md) for GA-Grasp.

One item = one view: :func:`simbench.learning.targets.build_example` on the view's
noisy depth, RGB, normals and its scene labels moved to the camera frame.
:func:`collate` batches items into one :class:`SparseTensor` (batch index in
column 0 of the coordinates) plus per-item label bins for the per-seed targets.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from simbench.dataset.storage import read_view, scene_dir, view_labels
from simbench.learning.ga_grasp_net import GAGraspConfig
from simbench.learning.sparse_tensor import SparseTensor
from simbench.learning.targets import MODALITIES, LabelBins, build_example

__all__ = ["GraspViewDataset", "collate", "list_views"]


def list_views(root: Path, split: str = "train") -> list[tuple[str, int, Path]]:
    """``(track, scene, view_path)`` of every complete view of ``split`` (train/test/all).

    A scene counts once its ``scene.json`` exists (the generator writes it last).
    Raises ValueError for a folder that is not a dataset or an unknown split.
    """
    root = Path(root)
    sp = root / "split.json"
    if not (root / "meta.json").is_file() or not sp.is_file():
        raise ValueError(f"{root} is not a simbench dataset (no meta.json / split.json)")
    if split not in ("train", "test", "all"):
        raise ValueError(f"split must be train, test or all, got {split!r}")
    info = json.loads(sp.read_text())
    out: list[tuple[str, int, Path]] = []
    for track, parts in sorted((k, v) for k, v in info.items() if isinstance(v, dict)):
        scenes = parts.get("train", []) + parts.get("test", []) if split == "all" else parts.get(split, [])
        for s in sorted(int(x) for x in scenes):
            d = scene_dir(root, track, s)
            if not (d / "scene.json").is_file():
                continue
            out += [(track, s, p) for p in sorted(d.glob("view_*.npz"))]
    return out


class GraspViewDataset(Dataset):  # type: ignore[type-arg]
    """Views of one split; ``ds[i]`` or ``ds.get(i, sample_seed)`` → example dict.

    Args:
        root: dataset folder.
        split: ``train`` / ``test`` (by ``split.json``) or ``all``.
        config: network config (points, voxel size, V, A, D).
        modalities: feature groups kept (others zeroed; seed Table 3).
        seed: base seed of the point sampling; item i without an explicit
            ``sample_seed`` uses ``crc32(seed, i)``.
        graspable_radius: see :mod:`simbench.learning.targets`.
    """

    def __init__(
        self,
        root: str | Path,
        split: str = "train",
        config: GAGraspConfig | None = None,
        modalities: tuple[str, ...] = tuple(MODALITIES),
        seed: int = 0,
        graspable_radius: float = 0.01,
    ) -> None:
        self.root = Path(root)
        self.config = config or GAGraspConfig()
        self.modalities = modalities
        self.seed = int(seed)
        self.graspable_radius = graspable_radius
        self.views = list_views(self.root, split)
        if not self.views:
            raise ValueError(f"no complete views in split {split!r} of {self.root}")
        self._labels: dict[Path, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.views)

    def _scene_labels(self, path: Path) -> np.ndarray:
        d = path.parent
        if d not in self._labels:
            self._labels[d] = np.load(d / "labels.npy")
        return self._labels[d]

    def get(self, i: int, sample_seed: int | None = None) -> dict[str, Any]:
        """Example of view ``i`` with point sampling seeded by ``sample_seed``."""
        track, scene, path = self.views[i]
        view = read_view(path)
        labels = view_labels(self._scene_labels(path), view).array
        if sample_seed is None:
            sample_seed = zlib.crc32(f"{self.seed}:{i}".encode())
        cfg = self.config
        ex = build_example(
            view,
            labels,
            num_points=cfg.num_points,
            voxel_size=cfg.voxel_size,
            num_views=cfg.num_views,
            num_angles=cfg.num_angles,
            num_depths=cfg.num_depths,
            modalities=self.modalities,
            graspable_radius=self.graspable_radius,
            rng=np.random.default_rng(sample_seed),
        )
        ex["source"] = f"{track}/scene_{scene:04d}/{path.name}"
        return ex

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.get(i)


def collate(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Batch examples: one SparseTensor with batch index b in ``coords[:, 0]``.

    Returns ``x`` (SparseTensor), ``voxel_xyz`` (N, 3), ``graspable`` (N,),
    ``labels`` (list of :class:`LabelBins`), ``sources`` (list of str).
    """
    coords = []
    for b, it in enumerate(items):
        c = it["coords"].clone()
        c[:, 0] = b
        coords.append(c)
    x = SparseTensor(torch.cat(coords), torch.cat([it["feats"] for it in items]), 1)
    labels: list[LabelBins] = [it["labels"] for it in items]
    return {
        "x": x,
        "voxel_xyz": torch.cat([it["voxel_xyz"] for it in items]),
        "graspable": torch.cat([it["graspable"] for it in items]),
        "labels": labels,
        "sources": [it.get("source", "") for it in items],
    }
