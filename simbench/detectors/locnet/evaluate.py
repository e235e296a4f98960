"""Held-out numbers of a trained LocNet on dataset views (what the model card reports).

For each evaluated view (``max_views`` spread evenly over the split):

* ``peak_precision``: of the ≤ 10 best heatmap peaks (:func:`~simbench.detectors.locnet.search.heatmap_peaks`,
  threshold 0), the share whose pixel has a heatmap target ≥ 0.3, i.e. lies within ~1.5 low-res
  px of a visible labelled grasp point; ``chance`` is the share of all pixels that do;
* ``va_top1`` / ``va_top5``: at up to 64 labelled pixels (target ≥ 0.3), whether the best
  (any of the 5 best) predicted view-angle classes is among the pixel's labelled classes;
  ``va_prior_top1`` is the same for a constant guess, the most frequent labelled class of
  the evaluated pixels (what a net that ignores the image could reach at best), and
  ``va_random_top1`` the expected top-1 hit rate of a uniformly random class;
* ``va_within30`` / ``va_prior_within30``: the same with a hit meaning the best class's
  rotation lies within 30° (GraspNet's NMS angle, finger-swap symmetric) of a labelled
  class's rotation at the pixel.
"""

from __future__ import annotations

import numpy as np
import torch

from simbench.detectors.locnet.data import POS_HEAT, LocNetViews
from simbench.detectors.locnet.net import LocNet
from simbench.detectors.locnet.search import heatmap_peaks
from simbench.detectors.locnet.targets import class_angles, multi_hot

__all__ = ["evaluate"]


@torch.no_grad()
def evaluate(model: LocNet, views: LocNetViews, max_views: int = 64, seed: int = 0) -> dict[str, float]:
    """Mean metrics over the views (module docstring); ``views`` counts the evaluated views."""
    model.eval()
    cfg = model.config
    rng = np.random.default_rng(seed)
    idx = np.unique(np.linspace(0, len(views) - 1, min(max_views, len(views))).round().astype(int))
    prec, chance, hot_all, top5_all = [], [], [], []
    for i in idx:
        t = views.get(int(i))
        logits, feats = model(torch.from_numpy(t.x.astype(np.float32))[None])
        heat = t.heat.astype(np.float32)
        pv, pu, _ = heatmap_peaks(torch.sigmoid(logits[0]).numpy(), 10, 0.0)
        if pv.size:
            prec.append(float(np.mean(heat[pv, pu] >= POS_HEAT)))
        chance.append(float(np.mean(heat >= POS_HEAT)))
        v, u = np.nonzero(heat >= POS_HEAT)
        if v.size == 0:
            continue
        pick = rng.choice(v.size, size=min(64, v.size), replace=False)
        v, u = v[pick], u[pick]
        hot = multi_hot(np.stack([u, v], 1), t.label_uv, t.label_cls, cfg.num_classes) > 0
        q = model.view_angle_at(feats, torch.zeros(len(v), dtype=torch.int64),
                                torch.as_tensor(v), torch.as_tensor(u))
        top5_all.append(torch.topk(q, 5, dim=1).indices.numpy())
        hot_all.append(hot)
    out = {"views": float(len(idx)), "peak_precision": float(np.mean(prec)) if prec else 0.0,
           "chance": float(np.mean(chance)) if chance else 0.0}
    if hot_all:
        hot = np.concatenate(hot_all)
        top5 = np.concatenate(top5_all)
        rows = np.arange(len(hot))
        out["va_top1"] = float(hot[rows, top5[:, 0]].mean())
        out["va_top5"] = float(hot[rows[:, None], top5].any(1).mean())
        out["va_prior_top1"] = float(hot[:, int(hot.sum(0).argmax())].mean())
        out["va_random_top1"] = float(hot.sum(1).mean() / hot.shape[1])
        near = class_angles(cfg.num_views, cfg.num_angles) < np.deg2rad(30.0)   # (C, C)
        prior = int(hot.sum(0).argmax())
        out["va_within30"] = float((hot & near[:, top5[:, 0]].T).any(1).mean())
        out["va_prior_within30"] = float((hot & near[:, prior][None]).any(1).mean())
        out["va_pixels"] = float(len(hot))
    return out
