"""Training loop of GA-Grasp on a simbench grasp dataset: resumable, logged, CPU/GPU.

``train(data_dir, out_dir, config, steps, batch_size, lr, seed, device)``:

* optimiser Adam, learning rate ``lr`` (default 1e-3) with cosine decay
  ``lr_t = lr · ½(1 + cos(π (t − 1)/T))`` over the ``T = steps`` of the call
  (Adam, initial lr 1e-3 and cosine decay are GA-Grasp §4.2's, docs/references.md; no
  warm-up).  Resuming with a larger ``steps``
  re-stretches the remaining schedule to the new T (recorded in the log's lr);
* deterministic: ``torch.manual_seed(seed)`` before the model is built; the
  views of step t are a function of ``(seed, t)`` only (epoch-wise permutations
  of the split — with ``track_repeat``'s repeated views, :func:`view_pool` —,
  ``numpy.random.default_rng(seed + epoch)``) and so is each
  item's point sampling, so a resumed run sees the same batches as an
  uninterrupted one;
* ``out_dir/train_log.csv``: one row per step, appended as soon as the step ends:
  ``step, loss, L_gp, L_v, L_a, L_d, L_s, L_w, lr, wall_s, voxels, graspable``
  (wall_s = seconds of that step, data loading included);
* ``out_dir/checkpoint.pt`` (model, optimiser, step, config, train settings)
  written atomically (temp file + ``os.replace``) every ``checkpoint_every``
  steps and at the end; an existing checkpoint is resumed from (its config must
  match); log rows after the checkpoint's step (from a run killed between
  checkpoints) are dropped, so the log never holds a step twice;
* at the end ``out_dir/model.pt`` (weights + config + modalities) and
  ``out_dir/model_card.md`` with the actual data dir, config, steps, wall time;
  AP is "not evaluated" (this module does not evaluate).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import platform
import time
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simbench.detectors.ga_grasp.data import GraspViewDataset, collate
from simbench.detectors.ga_grasp.losses import LossWeights, ga_grasp_loss
from simbench.detectors.ga_grasp.net import GAGraspConfig, GAGraspNet
from simbench.detectors.ga_grasp.targets import MODALITIES, SeedTargeter
from simbench.nn.checkpoints import atomic_save, read_log, write_log
from simbench.nn.sparse_tensor import SparseTensor
from simbench.nn.training import apply_loss, batch_indices, cosine_lr, resolve_device, restore_checkpoint

__all__ = [
    "LOG_FIELDS",
    "TrainResult",
    "config_from_dict",
    "init_from",
    "train",
    "view_pool",
]

LOSS_KEYS = ("loss", "L_gp", "L_v", "L_a", "L_d", "L_s", "L_w")
LOG_FIELDS = ("step", *LOSS_KEYS, "lr", "wall_s", "voxels", "graspable")


@dataclasses.dataclass
class TrainResult:
    """Summary of a :func:`train` call."""

    out_dir: Path
    start_step: int  # steps already done when the call began (0 = fresh)
    steps: int  # final step
    wall_s: float  # seconds of this call
    last: dict[str, float]  # last step's log row
    device: str


def view_pool(tracks: list[str], repeat: Mapping[str, int]) -> list[int]:
    """Dataset indices an epoch draws from: view ``i`` listed ``repeat[tracks[i]]`` times (else once).

    Repeating a track's views oversamples it (``{"transparent": 2}``: each glass view twice
    per epoch); an empty ``repeat`` is ``range(len(tracks))``, the plain epoch.
    """
    return [i for i, t in enumerate(tracks) for _ in range(int(repeat.get(t, 1)))]


def init_from(model: GAGraspNet, path: str | Path) -> tuple[int, int]:
    """Copy the tensors of ``path``'s ``model.pt`` whose names and shapes match into ``model``.

    The others keep their fresh initialisation, so a backbone trained with one head can start
    a network with another (e.g. ``grouping="none"`` → ``"cylinder"``).  A weight matrix
    that gained input columns (same outputs, more inputs: the grasp MLP's first layer when
    the grouped feature is appended) gets the old columns and zeros for the new ones, so the
    new network starts as the old one's function.  Returns ``(copied, fresh)``; raises
    ValueError when nothing matches (another network).
    """
    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # a truncated or foreign file: one line, not a traceback
        raise ValueError(f"--init {path}: not a model file ({exc.__class__.__name__})") from exc
    src = blob.get("model", blob) if isinstance(blob, dict) else None
    if not isinstance(src, dict):
        raise ValueError(f"--init {path}: not a model file (no weights inside)")
    own = model.state_dict()
    match = {k: v.to(own[k].dtype) for k, v in src.items() if k in own and own[k].shape == v.shape}
    for k, v in src.items():
        o = own.get(k)
        if o is not None and o.dim() == v.dim() == 2 and o.shape[0] == v.shape[0] and o.shape[1] > v.shape[1]:
            w = torch.zeros_like(o)
            w[:, : v.shape[1]] = v.to(o.dtype)
            match[k] = w
    if not match:
        raise ValueError(f"--init {path}: no tensor matches this network")
    model.load_state_dict({**own, **match})
    return len(match), len(own) - len(match)


def config_from_dict(d: dict[str, Any]) -> GAGraspConfig:
    """``GAGraspConfig`` from ``dataclasses.asdict`` output (e.g. ``model.pt["config"]``)."""
    d = dict(d)
    d.setdefault("grouping", "none")  # written before the head had cylinder grouping
    for k in ("encoder_channels", "decoder_channels"):
        if k in d:
            d[k] = tuple(d[k])
    return GAGraspConfig(**d)


def _repeat_text(repeat: Mapping[str, int] | None) -> str:
    return "".join(f"; {t} views {r}× per epoch" for t, r in sorted((repeat or {}).items()))


def _model_card(
    out_dir: Path,
    data_dir: Path,
    cfg: GAGraspConfig,
    settings: dict[str, Any],
    steps: int,
    wall_total: float,
    last: dict[str, float],
    n_views: int,
    n_params: int,
) -> str:
    cfg_json = json.dumps(dataclasses.asdict(cfg), indent=1)
    loss_line = ", ".join(f"{k} = {last[k]:.4g}" for k in LOSS_KEYS if k in last)
    return f"""# GA-Grasp model card (simbench)

Trained by `simbench train ga_grasp` (simbench/detectors/ga_grasp/train.py). Every number here is
measured by this run; nothing was evaluated that is not listed.

| field | value |
|---|---|
| data | `{data_dir}` (split `train`, {n_views} views{_repeat_text(settings.get('track_repeat'))}) |
| steps | {steps} (batch size {settings['batch_size']}) |
| optimiser | Adam, lr {settings['lr']} with cosine decay over the last run's steps |
| seed | {settings['seed']} |
| modalities | {','.join(settings['modalities'])} (others zeroed; GA-Grasp Table 3 ablation) |
| targets | view spreading {settings['view_spread_deg']}°, {'soft' if settings['soft_targets'] else 'one-hot'} angle/depth CE |
| started from | {settings['init_weights'] or 'a fresh initialisation'} |
| device | {settings['device']} ({platform.processor() or platform.machine()}) |
| parameters | {n_params:,} |
| training wall time | {wall_total:.1f} s (sum over all runs/resumes) |
| last-step losses | {loss_line} |
| AP (GraspNet protocol) | not evaluated |

Loss: eq. (1) of GA-Grasp §3.5, weights {dataclasses.asdict(LossWeights())}
(simbench/detectors/ga_grasp/losses.py). Targets: simbench/detectors/ga_grasp/targets.py (module docstring).
Per-step losses: `train_log.csv`.

Config (`GAGraspConfig`):

```json
{cfg_json}
```
"""


def train(
    data_dir: str | Path,
    out_dir: str | Path,
    config: GAGraspConfig | None = None,
    steps: int = 1000,
    batch_size: int = 2,
    lr: float = 1e-3,
    seed: int = 0,
    device: str = "auto",
    modalities: tuple[str, ...] = tuple(MODALITIES),
    checkpoint_every: int = 100,
    seed_radius: float = 0.02,
    graspable_radius: float = 0.01,
    view_spread_deg: float = 15.0,
    soft_targets: bool = True,
    init_weights: str | Path | None = None,
    track_repeat: Mapping[str, int] | None = None,
    log: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train (or resume) GA-Grasp; see the module docstring for the files written.

    ``view_spread_deg`` / ``soft_targets``: :class:`SeedTargeter`'s view spreading and
    the soft angle/depth CE of :func:`ga_grasp_loss` (0 / False = nearest-view,
    one-hot targets).  ``init_weights``: a ``model.pt`` whose weights a *fresh*
    run starts from (:func:`init_from`: matching tensors copied; new optimiser, step 1);
    ignored when resuming.  ``track_repeat``: views of a track listed that many times per
    epoch (:func:`view_pool`; e.g. ``{"transparent": 2}``), other tracks once.

    Raises ValueError on a bad dataset, an unknown track in ``track_repeat``, a checkpoint
    whose config or target/sampling settings differ, init weights sharing no tensor, or a
    checkpoint already past ``steps``.
    """
    t_call = time.perf_counter()
    data_dir, out = Path(data_dir), Path(out_dir)
    cfg = config or GAGraspConfig()
    if steps < 1 or batch_size < 1 or checkpoint_every < 1:
        raise ValueError("steps, batch size and checkpoint interval must be positive")
    dev = resolve_device(device)
    ds = GraspViewDataset(data_dir, "train", cfg, modalities, seed, graspable_radius)
    repeat = dict(track_repeat or {})
    tracks = [t for t, _, _ in ds.views]
    for t, r in repeat.items():
        if t not in tracks or int(r) < 1:
            raise ValueError(f"track repeat {t}={r}: tracks of this dataset are "
                             f"{', '.join(sorted(set(tracks)))}, repeats at least 1")
    pool = view_pool(tracks, repeat)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, log_path = out / "checkpoint.pt", out / "train_log.csv"

    torch.manual_seed(seed)
    np.random.seed(seed % (2**32))
    model = GAGraspNet(cfg).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    start, wall_prev = 0, 0.0
    if ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location=dev, weights_only=False)
        if ck["config"] != dataclasses.asdict(cfg):
            raise ValueError(
                f"{ckpt_path} was trained with a different config; use another --out "
                "or the same options"
            )
        if tuple(ck["settings"]["modalities"]) != tuple(modalities):
            raise ValueError(f"{ckpt_path} was trained with modalities {ck['settings']['modalities']}")
        # A checkpoint from before --track-repeat existed drew every view once.
        for key, now in (("view_spread_deg", view_spread_deg), ("soft_targets", soft_targets),
                         ("track_repeat", repeat)):
            was = ck["settings"].get(key, {} if key == "track_repeat" else now)
            if was != now:
                raise ValueError(f"{ckpt_path} was trained with {key} = {was}")
        start, wall_prev = restore_checkpoint(ck, model, opt, steps, ckpt_path)
        if log:
            log(f"resuming from {ckpt_path} at step {start}")
    elif init_weights is not None:
        copied, fresh = init_from(model, init_weights)
        if log:
            log(f"starting from {init_weights}: {copied} tensors copied, {fresh} new (fresh init)")
    rows: list[dict[str, Any]] = list(read_log(log_path, start)) if start else []
    settings = {
        "batch_size": batch_size,
        "lr": lr,
        "seed": seed,
        "modalities": list(modalities),
        "device": str(dev),
        "seed_radius": seed_radius,
        "graspable_radius": graspable_radius,
        "view_spread_deg": view_spread_deg,
        "soft_targets": soft_targets,
        "init_weights": str(init_weights) if init_weights is not None else None,
        "track_repeat": repeat,
        "data_dir": str(data_dir),
    }

    def save_ckpt(step: int, wall: float) -> None:
        atomic_save(
            {
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "step": step,
                "config": dataclasses.asdict(cfg),
                "settings": settings,
                "wall_s": wall,
            },
            ckpt_path,
        )
        write_log(log_path, rows, LOG_FIELDS)

    write_log(log_path, rows, LOG_FIELDS)  # header + the rows up to the checkpoint (drops later ones)
    model.train()
    wall_run = 0.0
    last: dict[str, float] = {}
    step = start
    for step in range(start + 1, steps + 1):
        t0 = time.perf_counter()
        cur_lr = cosine_lr(step, steps, lr)
        for g in opt.param_groups:
            g["lr"] = cur_lr
        idx = [pool[k] for k in batch_indices(step, batch_size, len(pool), seed)]
        items = [
            ds.get(i, zlib.crc32(f"{seed}:{step}:{j}".encode())) for j, i in enumerate(idx)
        ]
        b = collate(items)
        x = SparseTensor(b["x"].coords.to(dev), b["x"].feats.to(dev), 1)
        graspable = b["graspable"].to(dev)
        targeter = SeedTargeter(
            b["labels"], cfg.num_views, cfg.num_angles, cfg.num_depths, seed_radius, view_spread_deg
        )
        opt.zero_grad(set_to_none=True)
        out_net = model(x, graspable=graspable, label_fn=targeter, voxel_xyz=b["voxel_xyz"].to(dev))
        targets = {"graspable": graspable, **out_net["seed_targets"]}
        losses = ga_grasp_loss(out_net, targets, soft=soft_targets)
        apply_loss(opt, losses, step)
        dt = time.perf_counter() - t0
        wall_run += dt
        last = {k: float(losses[k].detach()) for k in LOSS_KEYS}
        row: dict[str, Any] = {"step": step, **{k: f"{v:.6g}" for k, v in last.items()}}
        row.update(
            lr=f"{cur_lr:.6g}",
            wall_s=f"{dt:.4f}",
            voxels=len(x),
            graspable=int(graspable.sum()),
        )
        rows.append(row)
        with log_path.open("a", newline="") as f:  # one row per step, flushed now
            csv.DictWriter(f, fieldnames=list(LOG_FIELDS)).writerow(row)
        if log:
            log(
                f"step {step}/{steps} loss {last['loss']:.4f} (gp {last['L_gp']:.3f} v {last['L_v']:.4f} "
                f"a {last['L_a']:.3f} d {last['L_d']:.3f} s {last['L_s']:.3f} w {last['L_w']:.3f}) "
                f"lr {cur_lr:.2e} {dt:.2f} s"
            )
        if step % checkpoint_every == 0 and step < steps:
            save_ckpt(step, wall_prev + wall_run)
    wall_total = wall_prev + wall_run
    if steps > start or not ckpt_path.is_file():
        save_ckpt(steps, wall_total)
    if not last and rows:
        last = {k: float(rows[-1][k]) for k in LOSS_KEYS}
    atomic_save(
        {"model": model.state_dict(), "config": dataclasses.asdict(cfg), "modalities": list(modalities)},
        out / "model.pt",
    )
    (out / "model_card.md").write_text(
        _model_card(out, data_dir, cfg, settings, steps, wall_total, last, len(ds), model.num_parameters())
    )
    return TrainResult(out, start, steps, time.perf_counter() - t_call, last, str(dev))
