"""``simbench train ga_grasp``: the parser (:func:`add_train_command`) and the command."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from simbench.api.argtypes import positive_float as _positive_float
from simbench.api.argtypes import positive_int as _positive_int
from simbench.api.argtypes import train_paths_error
from simbench.api.argtypes import usage_error as _usage

__all__ = ["add_train_command"]

def _parse_repeat(text: str | None) -> dict[str, int]:
    """``"transparent=2,general=1"`` -> ``{"transparent": 2, "general": 1}``."""
    out: dict[str, int] = {}
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        track, eq, n = part.partition("=")
        if not eq or not n.strip().isdigit() or int(n) < 1:
            raise ValueError(f"--track-repeat {part!r}: expected TRACK=N with N >= 1")
        out[track.strip()] = int(n)
    return out


def cmd_train_ga_grasp(args: argparse.Namespace) -> int:
    """Train (or resume) GA-Grasp on a dataset's train split; see simbench/detectors/ga_grasp/train.py."""
    from simbench.detectors.ga_grasp.net import GAGraspConfig
    from simbench.detectors.ga_grasp.targets import parse_modalities
    from simbench.detectors.ga_grasp.train import train

    data, out = Path(args.data), Path(args.out)
    if why := train_paths_error(data, out):
        return _usage(why)
    if args.init is not None and not Path(args.init).is_file():
        return _usage(f"--init {args.init}: no such file")
    if not 0.0 <= args.view_spread_deg <= 90.0:
        return _usage("--view-spread-deg must be between 0 and 90")
    try:
        modalities = parse_modalities(args.modalities)
        repeat = _parse_repeat(args.track_repeat)
    except ValueError as exc:
        return _usage(str(exc))
    cfg = GAGraspConfig(
        width_multiplier=args.width_multiplier,
        num_points=args.points,
        num_seeds=args.seeds,
        grouping=args.grouping,
    )
    log = None if args.quiet else (lambda s: print(s, flush=True))
    try:
        res = train(
            data,
            out,
            cfg,
            steps=args.steps,
            batch_size=args.batch_size,
            lr=args.lr,
            seed=args.seed,
            device=args.device,
            modalities=modalities,
            checkpoint_every=args.checkpoint_every,
            view_spread_deg=args.view_spread_deg,
            soft_targets=not args.hard_targets,
            init_weights=args.init,
            track_repeat=repeat,
            log=log,
        )
    except ValueError as exc:
        return _usage(str(exc))
    done = res.steps - res.start_step
    print(
        f"trained {done} steps ({res.start_step} -> {res.steps}) on {res.device} in {res.wall_s:.1f} s; "
        f"last loss {res.last.get('loss', float('nan')):.4f}; model in {out / 'model.pt'}"
    )
    return 0


def add_train_command(tsub: Any, name: str = "ga_grasp") -> None:
    """Add ``train ga_grasp`` to the ``simbench train`` sub-parsers."""
    g = tsub.add_parser(name, help="train GA-Grasp on a dataset's train split (resumable)")
    g.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
    g.add_argument("--out", required=True, help="output folder (log, checkpoint, model, card); rerun to resume")
    g.add_argument("--steps", type=_positive_int, default=1000, help="total optimiser steps (default 1000)")
    g.add_argument("--batch-size", type=_positive_int, default=2, help="views per step (default 2)")
    g.add_argument("--lr", type=_positive_float, default=1e-3, help="initial learning rate, cosine decay (default 1e-3)")
    g.add_argument("--width-multiplier", type=_positive_float, default=1.0,
                   help="network channel multiplier (default 1.0 = the GA-Grasp paper's network)")
    g.add_argument("--points", type=_positive_int, default=20000, help="points sampled per view (default 20000)")
    g.add_argument("--seeds", type=_positive_int, default=1024, help="FPS seeds M (default 1024)")
    g.add_argument("--modalities", default="rgb,depth,normal",
                   help="feature groups kept, comma list of rgb,depth,normal (others zeroed; default all)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                   help="auto = CUDA if available else CPU (default auto)")
    g.add_argument("--checkpoint-every", type=_positive_int, default=100,
                   help="write checkpoint.pt every N steps (default 100; always at the end)")
    g.add_argument("--view-spread-deg", type=float, default=15.0,
                   help="a label counts for every network view within this angle of its approach "
                        "(our labels use 24 views, the network 300; 0 = nearest view only; default 15)")
    g.add_argument("--hard-targets", action="store_true",
                   help="one-hot angle/depth CE targets (the argmax cell) instead of the score-weighted ones")
    g.add_argument("--init", default=None, metavar="MODEL_PT",
                   help="start a fresh run from these weights: tensors of matching name and shape are copied, "
                        "the rest start fresh (e.g. simbench/policies/ga_grasp/model.pt)")
    g.add_argument("--track-repeat", default=None, metavar="TRACK=N,...",
                   help="list a track's views N times per epoch (oversampling, e.g. transparent=2; default all once)")
    g.add_argument("--grouping", default="cylinder", choices=["cylinder", "none"],
                   help="grasp head seed grouping: GSNet's cylinder crop (default) or none (for checkpoints trained without grouping)")
    g.add_argument("--quiet", action="store_true", help="no per-step lines")
    g.set_defaults(func=cmd_train_ga_grasp)
