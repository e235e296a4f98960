"""Held-out numbers of a planar net on a dataset split: map loss and top-1 map accuracy.

For each steep view of the split (:class:`~simbench.detectors.planar.data.PlanarViewDataset`):

- ``loss``: the training loss (:func:`~simbench.detectors.planar.losses.map_losses`) on the view;
- **top-1 hit**: the best peak of the smoothed predicted Q (:mod:`simbench.detectors.planar.decode`)
  is a hit when it lies on a labelled pixel (target Q > 0) and its angle is within 30° of
  the label angle there, ``|θ̂ − θ| mod π ≤ 30°`` — the angle half of the Cornell/Jacquard
  "rectangle metric" GG-CNN and GR-ConvNet report (the IoU > 25 % half needs one rectangle
  per grasp, and a labelled pixel stands in for it; a simplification).

``top1_hit`` is the mean over views; views without any planar label are skipped.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from simbench.detectors.planar.data import PlanarViewDataset
from simbench.detectors.planar.decode import find_peaks, smooth_maps
from simbench.detectors.planar.losses import map_losses
from simbench.detectors.planar.nets import NetConfig

__all__ = ["ANGLE_TOL_DEG", "top1_hit", "evaluate"]

ANGLE_TOL_DEG = 30.0   # the rectangle metric's angle tolerance (Jiang et al. 2011; GG-CNN)


def top1_hit(pred: np.ndarray, target: np.ndarray) -> bool:
    """Whether the best peak of ``pred`` (4, S, S) lands on a label of ``target`` at its angle."""
    q, theta, _ = smooth_maps(pred)
    r, c = find_peaks(q, threshold=-np.inf, max_grasps=1)
    if len(r) == 0 or target[0, r[0], c[0]] <= 0:
        return False
    t_theta = 0.5 * np.arctan2(target[2, r[0], c[0]], target[1, r[0], c[0]])
    d = abs((theta[r[0], c[0]] - t_theta + np.pi / 2) % np.pi - np.pi / 2)
    return bool(d <= np.radians(ANGLE_TOL_DEG))


def evaluate(model: torch.nn.Module, data_dir: Path, cfg: NetConfig, split: str = "test",
             max_views: int = 64) -> dict[str, float]:
    """``{views, loss, top1_hit}`` over up to ``max_views`` evenly spaced split views
    (``{views: 0}`` when the split has none)."""

    try:
        ds = PlanarViewDataset(Path(data_dir), split, cfg)
    except ValueError:
        return {"views": 0}
    idx = np.unique(np.linspace(0, len(ds) - 1, min(max_views, len(ds))).round().astype(int))
    losses, hits = [], []
    model.eval()
    with torch.no_grad():
        for i in idx:
            x, y = ds.get(int(i))
            pred = model(x[None])
            losses.append(float(map_losses(pred, y[None], cfg.arch)["loss"]))
            if float(y[0].max()) > 0:
                hits.append(top1_hit(pred[0].numpy(), y.numpy()))
    return {"views": float(len(idx)), "loss": float(np.mean(losses)),
            "top1_hit": float(np.mean(hits)) if hits else float("nan")}
