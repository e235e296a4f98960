"""Training loop of LocNet + ViewAngleNet on a simbench grasp dataset: seeded, resumable, logged.

Loss of one step (targets: :mod:`simbench.detectors.locnet.targets`):

* location, per pixel, BCE of the logit ``z`` against the soft heatmap ``H ∈ [0, 1]``
  weighted ``w = 1 + 4H`` (the labelled region is ~10 % of the pixels):
  ``L_loc = Σ w·BCE(z, H) / Σ w``;
* view-angle, at the sampled labelled pixels: cross-entropy of the softmax over the V·A
  classes against the pixel's score-valued multi-hot target, smoothed over nearby rotations
  (``y' = y·K``, :func:`simbench.detectors.locnet.targets.class_kernel`) and normalised to a
  distribution, ``L_va = mean_p −Σ_c (y'_pc / Σ_c' y'_pc') log softmax(z_p)_c`` (softmax with normalised
  multi-hot targets: Mahajan et al. 2018, multi-label ranking). The paper trains independent
  per-class confidences (multi-label BCE, §2.2); that variant (sum of 400
  BCEs) stays below a constant most-frequent-class guess after 150 steps (held-out top-1
  2.7 % vs 3.5 %), too slow for a minutes-long CPU run;
* ``loss = L_loc + L_va``.

Optimiser Adam, lr 1e-3 (Chu et al. §4.2); the paper's ÷10 every 20 epochs does not fit a
few-epoch CPU run, so the lr decays by a cosine over the run
(:func:`simbench.detectors.ga_grasp.train.cosine_lr`). Batches are a function of ``(seed, step)``
(:func:`simbench.nn.training.batch_indices`, jitter/pixel RNG seeded by ``(seed, step)``),
so a resumed run sees the batches an uninterrupted one would.

Files in ``out_dir``: ``train_log.csv`` (one row per step, appended as it ends:
``step, loss, L_loc, L_va, lr, wall_s, va_pixels``), ``checkpoint.pt`` (atomic: temp file +
``os.replace``; every ``checkpoint_every`` steps and at the end; rows logged after it are
dropped on resume), ``model.pt`` (weights + config) and ``model_card.md``.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F

from simbench.detectors.locnet.data import LocNetViews, make_batch
from simbench.detectors.locnet.net import LocNet, LocNetConfig
from simbench.detectors.locnet.targets import class_kernel
from simbench.nn.checkpoints import atomic_save, read_log, write_log
from simbench.nn.training import apply_loss, batch_indices, cosine_lr, resolve_device, restore_checkpoint

__all__ = ["LOG_FIELDS", "TrainResult", "locnet_loss", "train"]

LOG_FIELDS = ("step", "loss", "L_loc", "L_va", "lr", "wall_s", "va_pixels")
VA_WEIGHT = 1.0


@dataclass
class TrainResult:
    """Summary of a :func:`train` call."""

    out_dir: Path
    start_step: int
    steps: int
    wall_s: float          # this call, seconds
    wall_total_s: float    # all calls (resumes) together
    last: dict[str, float]
    n_views: int
    n_params: int


def locnet_loss(model: LocNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """``loss``, ``L_loc``, ``L_va`` of a batch (module docstring)."""
    logits, feats = model(batch["x"])
    heat = batch["heat"]
    w = 1.0 + 4.0 * heat
    l_loc = (w * F.binary_cross_entropy_with_logits(logits, heat, reduction="none")).sum() / w.sum()
    if batch["b"].numel():
        va = model.view_angle_at(feats, batch["b"], batch["v"], batch["u"])
        cfg = model.config
        kern = torch.from_numpy(class_kernel(cfg.num_views, cfg.num_angles)).to(va.device)
        y = batch["va"] @ kern
        y = y / y.sum(1, keepdim=True).clamp_min(1e-6)
        l_va = VA_WEIGHT * -(y * F.log_softmax(va, dim=1)).sum(1).mean()
    else:
        l_va = logits.sum() * 0.0
    return {"loss": l_loc + l_va, "L_loc": l_loc, "L_va": l_va}








def train(data_dir: str | Path, out_dir: str | Path, config: LocNetConfig | None = None,
          steps: int = 600, batch_size: int = 8, lr: float = 1e-3, seed: int = 0,
          pixels_per_view: int = 64, checkpoint_every: int = 50,
          cache_dir: str | Path | None = None, device: str = "cpu",
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Train (or resume) on the ``train`` split of ``data_dir``; files as in the module doc.

    Raises ValueError on a bad dataset, a checkpoint with another config or settings, or a
    checkpoint past ``steps``.
    """
    t_call = time.perf_counter()
    cfg = config or LocNetConfig()
    if steps < 1 or batch_size < 1 or checkpoint_every < 1 or pixels_per_view < 1:
        raise ValueError("steps, batch size, pixels per view and checkpoint interval must be positive")
    dev = resolve_device(device)
    ds = LocNetViews(data_dir, "train", cache_dir, cfg.scale)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, log_path = out / "checkpoint.pt", out / "train_log.csv"
    settings = {"batch_size": batch_size, "lr": lr, "seed": seed, "pixels_per_view": pixels_per_view}
    torch.manual_seed(seed)
    model = LocNet(cfg).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    start, wall_prev = 0, 0.0
    if ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location=dev, weights_only=False)
        if ck["config"] != cfg.to_dict() or ck["settings"] != settings:
            raise ValueError(f"{ckpt_path} was trained with other options; "
                             "use another --out or the same options")
        start, wall_prev = restore_checkpoint(ck, model, opt, steps, ckpt_path)
        if log:
            log(f"resuming from {ckpt_path} at step {start}")
    rows: list[dict[str, Any]] = list(read_log(log_path, start)) if start else []
    write_log(log_path, rows, LOG_FIELDS)

    def save_ckpt(step: int, wall: float) -> None:
        atomic_save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                      "config": cfg.to_dict(), "settings": settings, "wall_s": wall,
                      "data_dir": str(data_dir), "n_views": len(ds)}, ckpt_path)
        write_log(log_path, rows, LOG_FIELDS)

    model.train()
    wall_run, last = 0.0, {}
    for step in range(start + 1, steps + 1):
        t0 = time.perf_counter()
        cur_lr = cosine_lr(step, steps, lr)
        for g in opt.param_groups:
            g["lr"] = cur_lr
        rng = np.random.default_rng([seed, step])
        items = [ds.get(i) for i in batch_indices(step, batch_size, len(ds), seed)]
        batch = {k: v.to(dev) for k, v in make_batch(items, rng, cfg.num_classes, pixels_per_view).items()}
        opt.zero_grad(set_to_none=True)
        losses = locnet_loss(model, batch)
        apply_loss(opt, losses, step)
        dt = time.perf_counter() - t0
        wall_run += dt
        last = {k: float(v.detach()) for k, v in losses.items()}
        row = {"step": step, **{k: f"{v:.6g}" for k, v in last.items()}, "lr": f"{cur_lr:.6g}",
               "wall_s": f"{dt:.4f}", "va_pixels": int(batch["b"].numel())}
        rows.append(row)
        with log_path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=list(LOG_FIELDS)).writerow(row)
        if log:
            log(f"step {step}/{steps} loss {last['loss']:.4f} (loc {last['L_loc']:.4f} "
                f"va {last['L_va']:.4f}) lr {cur_lr:.2e} {dt:.2f} s")
        if step % checkpoint_every == 0 and step < steps:
            save_ckpt(step, wall_prev + wall_run)
    wall_total = wall_prev + wall_run
    if steps > start or not ckpt_path.is_file():
        save_ckpt(steps, wall_total)
    if not last and rows:
        last = {k: float(rows[-1][k]) for k in ("loss", "L_loc", "L_va")}
    atomic_save({"model": model.state_dict(), "config": cfg.to_dict()}, out / "model.pt")
    return TrainResult(out, start, steps, time.perf_counter() - t_call, wall_total, last,
                       len(ds), model.num_parameters())
