"""Training loop of GG-CNN / GR-ConvNet on a simbench grasp dataset: seeded, resumable, logged.

``train(data_dir, out_dir, cfg, steps, batch_size, lr, seed)``:

* loss on the four maps (Q, cos 2θ, sin 2θ, width): GG-CNN's sum of per-map MSE
  (Morrison et al. 2018, §IV-C: "mean squared error"), GR-ConvNet's sum of per-map smooth L1
  (Kumra et al. 2020, §IV-D, "Smooth L1 loss ... also known as Huber loss");
* Adam, constant learning rate (default 1e-3; both papers train with Adam; the AAU handover
  thesis §4.1.3 found Adam better than SGD for GG-CNN on GraspNet);
* deterministic: ``torch.manual_seed(seed)`` before the model is built; the views of step t
  are consecutive slices of per-epoch permutations ``default_rng(seed + epoch)`` and each
  sample's flip and training window (``window``: a random ``window²`` square of the input,
  :mod:`simbench.detectors.planar.data`; None = the whole input) are a function of
  ``(seed, step, slot)``, so a resumed run sees the same batches as an uninterrupted one;
* ``out/train_log.csv``, one row per step, appended at once:
  ``step, loss, l_q, l_cos, l_sin, l_width, lr, wall_s``;
* ``out/checkpoint.pt`` (model, optimiser, step, config, settings, wall time) written
  atomically every ``checkpoint_every`` steps and at the end; an existing one is resumed
  (same config required); log rows past it are dropped;
* ``time_limit`` (seconds of this call): stop after the step that passes it, checkpoint,
  and write the model (the card says how many steps were done);
* at the end ``out/model.pt`` (weights + config) and ``out/model_card.md``, with the
  held-out numbers of :mod:`simbench.detectors.planar.evaluate` on the test split when it has views.
"""
from __future__ import annotations

import csv
import dataclasses
import time
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simbench.detectors.planar.card import model_card
from simbench.detectors.planar.data import PlanarViewDataset
from simbench.detectors.planar.evaluate import evaluate
from simbench.detectors.planar.losses import LOSS_KEYS, map_losses
from simbench.detectors.planar.nets import NetConfig, build_net
from simbench.nn.checkpoints import atomic_save, read_log, write_log
from simbench.nn.training import apply_loss, batch_indices, restore_checkpoint

__all__ = ["LOG_FIELDS", "TrainResult", "train"]

LOG_FIELDS = ("step", *LOSS_KEYS, "lr", "wall_s")


@dataclasses.dataclass
class TrainResult:
    """Summary of a :func:`train` call."""

    out_dir: Path
    start_step: int
    steps: int            # steps done in total (may be < requested after a time limit)
    wall_s: float
    last: dict[str, float]
    eval: dict[str, float]


def _augment(seed: int, step: int, slot: int, size: int,
             window: int | None) -> tuple[int, tuple[int, int, int] | None]:
    """Flip code and window of batch slot ``slot`` of ``step``: a function of those only."""
    h = zlib.crc32(f"{seed}:{step}:{slot}".encode())
    if window is None or window >= size:
        return h % 4, None
    rng = np.random.default_rng(h)
    r, c = rng.integers(0, size - window + 1, size=2)
    return h % 4, (int(r), int(c), window)


def train(data_dir: str | Path, out_dir: str | Path, cfg: NetConfig, steps: int = 1000,
          batch_size: int = 8, lr: float = 1e-3, seed: int = 0, checkpoint_every: int = 50,
          time_limit: float | None = None, eval_views: int = 64, window: int | None = None,
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Train (or resume) one planar net; see the module docstring for what is written.

    Raises ValueError on a bad dataset, a checkpoint of another config, or one past ``steps``.
    """
    t_call = time.perf_counter()
    data_dir, out = Path(data_dir), Path(out_dir)
    if steps < 1 or batch_size < 1 or checkpoint_every < 1:
        raise ValueError("steps, batch size and checkpoint interval must be positive")
    ds = PlanarViewDataset(data_dir, "train", cfg)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, log_path = out / "checkpoint.pt", out / "train_log.csv"
    torch.manual_seed(seed)
    model = build_net(cfg)
    if window is not None and window < cfg.size:
        with torch.no_grad():
            side = model(torch.zeros(1, cfg.in_channels, window, window)).shape[-1]
        if side != window:
            raise ValueError(f"--window {window} does not map to itself through {cfg.arch} "
                             f"(gives {side}); use a multiple of 12, e.g. 156")
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    start, wall_prev = 0, 0.0
    if ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        if ck["config"] != dataclasses.asdict(cfg):
            raise ValueError(f"{ckpt_path} was trained with config {ck['config']}; "
                             "use another --out or the same options")
        start, wall_prev = restore_checkpoint(ck, model, opt, steps, ckpt_path)
        if log:
            log(f"resuming from {ckpt_path} at step {start}")
    rows: list[dict[str, Any]] = list(read_log(log_path, start)) if start else []
    settings = {"batch_size": batch_size, "lr": lr, "seed": seed, "data_dir": str(data_dir),
                "train_views": len(ds), "window": window}

    def save_ckpt(step: int, wall: float) -> None:
        atomic_save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                      "config": dataclasses.asdict(cfg), "settings": settings, "wall_s": wall},
                     ckpt_path)
        write_log(log_path, rows, LOG_FIELDS)

    write_log(log_path, rows, LOG_FIELDS)
    model.train()
    wall_run, last, step = 0.0, {}, start
    for step in range(start + 1, steps + 1):
        t0 = time.perf_counter()
        idx = batch_indices(step, batch_size, len(ds), seed)
        items = [ds.get(i, *_augment(seed, step, j, cfg.size, window)) for j, i in enumerate(idx)]
        x = torch.stack([a for a, _ in items])
        y = torch.stack([b for _, b in items])
        opt.zero_grad(set_to_none=True)
        losses = map_losses(model(x), y, cfg.arch)
        apply_loss(opt, losses, step)
        dt = time.perf_counter() - t0
        wall_run += dt
        last = {k: float(v.detach()) for k, v in losses.items()}
        row = {"step": step, **{k: f"{last[k]:.6g}" for k in LOSS_KEYS}, "lr": f"{lr:.6g}",
               "wall_s": f"{dt:.4f}"}
        rows.append(row)
        with log_path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=list(LOG_FIELDS)).writerow(row)
        if log:
            log(f"step {step}/{steps} loss {last['loss']:.4f} (q {last['l_q']:.4f} cos "
                f"{last['l_cos']:.4f} sin {last['l_sin']:.4f} w {last['l_width']:.4f}) {dt:.2f} s")
        if time_limit is not None and time.perf_counter() - t_call > time_limit:
            if log:
                log(f"time limit {time_limit:.0f} s reached after step {step}")
            break
        if step % checkpoint_every == 0 and step < steps:
            save_ckpt(step, wall_prev + wall_run)
    wall_total = wall_prev + wall_run
    if step > start or not ckpt_path.is_file():
        save_ckpt(step, wall_total)
    if not last and rows:
        last = {k: float(rows[-1][k]) for k in LOSS_KEYS}
    model.eval()
    atomic_save({"model": model.state_dict(), "config": dataclasses.asdict(cfg)}, out / "model.pt")
    metrics = evaluate(model, data_dir, cfg, "test", max_views=eval_views)
    (out / "model_card.md").write_text(model_card(cfg, settings, step, wall_total, rows, metrics,
                                                  sum(p.numel() for p in model.parameters())))
    return TrainResult(out, start, step, time.perf_counter() - t_call, last, metrics)
