"""``torch.utils.data.Dataset`` over a simbench grasp dataset (docs/dataset.md) for GA-Grasp.

One item = one view: :func:`simbench.detectors.ga_grasp.targets.build_example` on the view's
noisy depth, RGB, normals and its scene labels moved to the camera frame.
:func:`collate` batches items into one :class:`SparseTensor` (batch index in
column 0 of the coordinates) plus per-item label bins for the per-seed targets.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from simbench.dataset.storage import list_views, read_view, view_labels
from simbench.detectors.ga_grasp.net import GAGraspConfig
from simbench.detectors.ga_grasp.targets import MODALITIES, build_example
from simbench.nn.grasp_bins import LabelBins
from simbench.nn.sparse_tensor import SparseTensor

__all__ = ["GraspViewDataset", "collate"]


class GraspViewDataset(Dataset):  # type: ignore[type-arg]
    """Views of one split; ``ds[i]`` or ``ds.get(i, sample_seed)`` → example dict.

    Args:
        root: dataset folder.
        split: ``train`` / ``test`` (by ``split.json``) or ``all``.
        config: network config (points, voxel size, V, A, D).
        modalities: feature groups kept (others zeroed; GA-Grasp Table 3).
        seed: base seed of the point sampling; item i without an explicit
            ``sample_seed`` uses ``crc32(seed, i)``.
        graspable_radius: see :mod:`simbench.detectors.ga_grasp.targets`.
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
