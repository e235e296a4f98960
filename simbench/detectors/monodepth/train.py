"""Training loop of the depth network on a simbench dataset: seeded, resumable, logged.

``train(data_dir, out_dir, config, steps, batch_size, crop, lr, seed)`` — the conventions of
:mod:`simbench.detectors.ga_grasp.train` (GA-Grasp):

* Adam, ``lr`` (default 1e-3) with cosine decay ``lr_t = lr · ½(1 + cos(π (t − 1)/T))``
  over ``T = steps`` (no warm-up);
* data: every view of the complete scenes of the ``train`` split (both tracks unless
  ``tracks`` says otherwise), loaded once into memory at network resolution
  (:mod:`simbench.detectors.monodepth.data`); batches of random crops, a function of ``(seed, step)``;
* ``out_dir/train_log.csv``: one row per step, appended as the step ends
  (``step, loss, l1, silog, grad, lr, wall_s``);
* ``out_dir/checkpoint.pt`` (model, optimiser, step, config, settings) written atomically
  every ``checkpoint_every`` steps and at the end; an existing one is resumed (same config
  and settings required); log rows after its step are dropped;
* at the end ``out_dir/model.pt`` (weights + config, what the detector loads) and
  ``out_dir/model_card.md`` (data, config, steps, wall time, loss summary).
"""
from __future__ import annotations

import csv
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simbench.detectors.monodepth.data import CropSampler, load_train_view, split_views
from simbench.detectors.monodepth.losses import depth_loss
from simbench.detectors.monodepth.net import DepthNet, DepthNetConfig
from simbench.detectors.monodepth.predict import MODEL_FORMAT
from simbench.nn.checkpoints import atomic_save, read_log, write_log
from simbench.nn.training import apply_loss, cosine_lr, restore_checkpoint

__all__ = ["LOG_FIELDS", "TrainResult", "cosine_lr", "train", "train_step"]

LOSS_KEYS = ("loss", "l1", "silog", "grad")
LOG_FIELDS = ("step", *LOSS_KEYS, "lr", "wall_s")


@dataclass
class TrainResult:
    """Summary of a :func:`train` call."""

    out_dir: Path
    start_step: int
    steps: int
    wall_s: float
    last: dict[str, float]


def train_step(model: DepthNet, opt: torch.optim.Optimizer, x: torch.Tensor,
               target: torch.Tensor) -> dict[str, float]:
    """One optimiser step on a batch; returns the loss terms before the step."""
    model.train()
    opt.zero_grad(set_to_none=True)
    losses = depth_loss(model(x), target)
    apply_loss(opt, losses)
    return {k: float(v.detach()) for k, v in losses.items()}








def _loss_summary(rows: list[dict[str, Any]]) -> str:
    """Mean loss of the first, middle and last 10 % of the steps (the curve in three numbers)."""
    loss = np.array([float(r["loss"]) for r in rows])
    if loss.size == 0:
        return "no steps"
    k = max(1, loss.size // 10)
    mid = loss.size // 2
    parts = [f"steps 1-{k}: {loss[:k].mean():.4f}",
             f"steps {mid + 1}-{mid + k}: {loss[mid:mid + k].mean():.4f}",
             f"steps {loss.size - k + 1}-{loss.size}: {loss[-k:].mean():.4f}"]
    return "; ".join(parts)


def _model_card(data_dir: Path, cfg: DepthNetConfig, settings: dict[str, Any], done: int,
                steps: int, wall: float, rows: list[dict[str, Any]], views: dict[str, tuple[int, int]],
                n_params: int) -> str:
    data_line = ", ".join(f"{t}: {s} scenes / {v} views" for t, (s, v) in sorted(views.items()))
    return f"""# monodepth model card (simbench)

Written by `simbench train monodepth` (simbench/detectors/monodepth/train.py); every number below is
measured by that run. Depth errors on the test split: see "Measured depth error" (added by
`python -m simbench.detectors.monodepth.evaluate --card`), absent if not evaluated.

| field | value |
|---|---|
| data | `{data_dir}`, split `train` ({data_line}; every {settings['view_stride']}. view); target `depth_clean` |
| network | DepthNet, channels {list(cfg.channels)}, input = camera image / {cfg.downsample}, {n_params:,} parameters |
| steps | {done} of a {steps}-step cosine schedule (batch {settings['batch_size']} crops of {settings['crop'][0]}×{settings['crop'][1]}, random flips) |
| optimiser | Adam, lr {settings['lr']}, cosine decay, seed {settings['seed']} |
| device | cpu, {settings['threads']} thread(s) ({platform.processor() or platform.machine()}) |
| training wall time | {wall:.1f} s (sum over runs; data loading included) |
| loss (L1 + SILog + 0.5·grad, log depth) | {_loss_summary(rows)} |

Per-step losses: `train_log.csv`.
"""


def train(data_dir: str | Path, out_dir: str | Path, config: DepthNetConfig | None = None,
          steps: int = 1000, batch_size: int = 8, crop: tuple[int, int] = (88, 128),
          lr: float = 1e-3, seed: int = 0, tracks: tuple[str, ...] | None = None,
          checkpoint_every: int = 100, threads: int = 1, time_limit_s: float | None = None,
          view_stride: int = 1,
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Train (or resume) the depth network; see the module doc. Raises ValueError on bad input.

    ``view_stride``: use views 0, s, 2s, … of each scene (fewer views to load, same scenes).
    ``time_limit_s``: stop after the step that passes this many seconds of this call (a
    shared machine's budget); the checkpoint, model and card are written at that step and
    a rerun resumes toward ``steps`` (the schedule stays the one of ``steps``).
    """
    t_call = time.perf_counter()
    data_dir, out = Path(data_dir), Path(out_dir)
    cfg = config or DepthNetConfig()
    if min(steps, batch_size, checkpoint_every, threads, view_stride, *crop) < 1:
        raise ValueError("steps, batch size, crop, checkpoint interval and threads must be positive")
    torch.set_num_threads(threads)
    refs = split_views(data_dir, "train", tracks)
    refs = [r for r in refs if int(r.path.stem.split("_")[-1]) % view_stride == 0]
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, log_path = out / "checkpoint.pt", out / "train_log.csv"
    settings = {"view_stride": view_stride, "batch_size": batch_size, "crop": list(crop), "lr": lr, "seed": seed,
                "tracks": sorted({r.track for r in refs}), "threads": threads}

    torch.manual_seed(seed)
    # channels_last: ~30 % faster convolutions on CPU here (measured, 1 thread).
    model = DepthNet(cfg).to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    start, wall_prev = 0, 0.0
    if ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        same = {k: v for k, v in ck["settings"].items() if k != "threads"} == {
            k: v for k, v in settings.items() if k != "threads"}
        if ck["config"] != cfg.to_dict() or not same:
            raise ValueError(f"{ckpt_path} was trained with other options; use another --out or the same options")
        start, wall_prev = restore_checkpoint(ck, model, opt, steps, ckpt_path)
        if log:
            log(f"resuming from {ckpt_path} at step {start}")

    t_load = time.perf_counter()
    views = [load_train_view(r, cfg.downsample) for r in refs]
    sampler = CropSampler(views, crop, seed, model.multiple)
    counts = {t: (len({r.scene for r in refs if r.track == t}), sum(r.track == t for r in refs))
              for t in settings["tracks"]}
    load_s = time.perf_counter() - t_load
    if log:
        log(f"loaded {len(views)} views ({counts}) in {load_s:.1f} s")

    rows: list[dict[str, Any]] = list(read_log(log_path, start)) if start else []
    write_log(log_path, rows, LOG_FIELDS)

    def save_ckpt(step: int, wall: float) -> None:
        atomic_save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                      "config": cfg.to_dict(), "settings": settings, "wall_s": wall}, ckpt_path)

    wall_run, last = load_s, {}
    step = start
    for step in range(start + 1, steps + 1):
        t0 = time.perf_counter()
        cur_lr = cosine_lr(step, steps, lr)
        for g in opt.param_groups:
            g["lr"] = cur_lr
        x, target = sampler.batch(step, batch_size)
        x = x.contiguous(memory_format=torch.channels_last)
        last = train_step(model, opt, x, target)
        dt = time.perf_counter() - t0
        wall_run += dt
        row = {"step": step, **{k: f"{last[k]:.6g}" for k in LOSS_KEYS}, "lr": f"{cur_lr:.6g}",
               "wall_s": f"{dt:.4f}"}
        rows.append(row)
        with log_path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=list(LOG_FIELDS)).writerow(row)
        if log and (step % 10 == 0 or step == steps):
            log(f"step {step}/{steps} loss {last['loss']:.4f} (l1 {last['l1']:.4f} silog "
                f"{last['silog']:.4f} grad {last['grad']:.4f}) lr {cur_lr:.2e} {dt:.2f} s")
        if step % checkpoint_every == 0 and step < steps:
            save_ckpt(step, wall_prev + wall_run)
        if time_limit_s is not None and time.perf_counter() - t_call >= time_limit_s:
            if log and step < steps:
                log(f"time limit {time_limit_s:.0f} s reached at step {step} of {steps}")
            break
    done = step
    wall = wall_prev + wall_run
    save_ckpt(done, wall)
    if not last and rows:
        last = {k: float(rows[-1][k]) for k in LOSS_KEYS}
    atomic_save({"format": MODEL_FORMAT, "model": model.state_dict(), "config": cfg.to_dict()},
                 out / "model.pt")
    (out / "model_card.md").write_text(
        _model_card(data_dir, cfg, settings, done, steps, wall, rows, counts, model.num_parameters()))
    return TrainResult(out, start, done, time.perf_counter() - t_call, last)
