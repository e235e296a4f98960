"""``simbench train ggcnn`` and ``simbench train grconvnet`` (hooked in by simbench/detectors/ga_grasp/cli.py)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from simbench.api.argtypes import positive_float as _positive_float
from simbench.api.argtypes import positive_int, train_paths_error
from simbench.api.argtypes import usage_error as _usage

__all__ = ["add_train_command", "cmd_train_planar"]

# GR-ConvNet width-reduced for a few CPU minutes: C = 16 (the paper's C = 32; 479 156
# parameters instead of ≈ 1.9 M, a quarter of the compute per pixel).
DEFAULT_CHANNELS = {"ggcnn": 32, "grconvnet": 16}
# The AAU handover thesis (§4.1.3) uses batch 8 by default (16 best on GraspNet); 4 here
# doubles the number of updates in a CPU budget of a few minutes.
DEFAULT_BATCH = {"ggcnn": 4, "grconvnet": 4}



def cmd_train_planar(args: argparse.Namespace) -> int:
    """Train (or resume) GG-CNN or GR-ConvNet on a dataset's train split."""
    import torch

    from simbench.detectors.planar.nets import NetConfig
    from simbench.detectors.planar.train import train

    data, out = Path(args.data), Path(args.out)
    if why := train_paths_error(data, out):
        return _usage(why)
    torch.set_num_threads(args.threads)
    cfg = NetConfig(args.model, 1 if args.model == "ggcnn" else 4,
                    getattr(args, "channels", None) or DEFAULT_CHANNELS[args.model])
    log = None if args.quiet else (lambda s: print(s, flush=True))
    try:
        res = train(data, out, cfg, steps=args.steps,
                    batch_size=args.batch_size or DEFAULT_BATCH[args.model], lr=args.lr,
                    seed=args.seed, checkpoint_every=args.checkpoint_every,
                    time_limit=args.time_limit, window=args.window, log=log)
    except ValueError as exc:
        return _usage(str(exc))
    held = (f"; test top-1 hit {100 * res.eval['top1_hit']:.1f} % on {int(res.eval['views'])} views"
            if res.eval.get("views") else "")
    print(f"trained {res.steps - res.start_step} steps ({res.start_step} -> {res.steps}) in "
          f"{res.wall_s:.1f} s; last loss {res.last.get('loss', float('nan')):.4f}{held}; "
          f"model in {out / 'model.pt'}")
    return 0


def add_train_command(tsub: Any, name: str) -> None:
    """Add ``train ggcnn`` or ``train grconvnet`` (``name``) to the ``simbench train`` sub-parsers."""
    helps = {"ggcnn": "train GG-CNN (depth, 300²) on a dataset's train split (resumable)",
             "grconvnet": "train GR-ConvNet (RGB-D, 224²) on a dataset's train split (resumable)"}
    for model, text in helps.items():
        if model != name:
            continue
        p = tsub.add_parser(model, help=text)
        p.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
        p.add_argument("--out", required=True, help=f"output folder, e.g. simbench/policies/{model}/ (rerun to resume)")
        p.add_argument("--steps", type=positive_int, default=400, help="total optimiser steps (default 400)")
        p.add_argument("--batch-size", type=positive_int, default=None,
                       help=f"views per step (default {DEFAULT_BATCH[model]})")
        p.add_argument("--lr", type=_positive_float, default=1e-3, help="Adam learning rate (default 1e-3)")
        if model == "grconvnet":  # GG-CNN's filter counts are fixed by the paper
            p.add_argument("--channels", type=positive_int, default=None,
                           help=f"network width C (default {DEFAULT_CHANNELS[model]}; paper 32)")
        p.add_argument("--window", type=positive_int, default=None,
                       help="train on random WINDOW² squares of the input (fully convolutional "
                            "nets; cheaper steps); default the whole input")
        p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
        p.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
        p.add_argument("--time-limit", type=_positive_float, default=None,
                       help="stop after the step that passes this many seconds (default none)")
        p.add_argument("--checkpoint-every", type=positive_int, default=50,
                       help="write checkpoint.pt every N steps (default 50; always at the end)")
        p.add_argument("--quiet", action="store_true", help="no per-step lines")
        p.set_defaults(func=cmd_train_planar, model=model)
