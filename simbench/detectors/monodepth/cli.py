"""``simbench train monodepth`` (added by :func:`simbench.detectors.ga_grasp.cli.add_learning_commands`)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from simbench.api.argtypes import positive_float as _positive_float
from simbench.api.argtypes import positive_int, train_paths_error
from simbench.api.argtypes import usage_error as _usage

__all__ = ["add_train_command", "cmd_train_monodepth"]



def _channels(text: str) -> tuple[int, ...]:
    try:
        ch = tuple(int(c) for c in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if len(ch) < 2 or min(ch) < 1:
        raise argparse.ArgumentTypeError(f"need at least 2 positive widths, got {text!r}")
    return ch


def cmd_train_monodepth(args: argparse.Namespace) -> int:
    """Train (or resume) the depth network; see simbench/detectors/monodepth/train.py."""
    from simbench.detectors.monodepth.net import DepthNetConfig
    from simbench.detectors.monodepth.train import train

    data, out = Path(args.data), Path(args.out)
    if why := train_paths_error(data, out):
        return _usage(why)
    cfg = DepthNetConfig(channels=args.channels, downsample=args.downsample)
    tracks = tuple(args.tracks.split(",")) if args.tracks else None
    log = None if args.quiet else (lambda s: print(s, flush=True))
    try:
        res = train(data, out, cfg, steps=args.steps, batch_size=args.batch_size,
                    crop=(args.crop_height, args.crop_width), lr=args.lr, seed=args.seed,
                    tracks=tracks, checkpoint_every=args.checkpoint_every, threads=args.threads,
                    time_limit_s=args.time_limit, view_stride=args.view_stride, log=log)
    except ValueError as exc:
        return _usage(str(exc))
    print(f"trained {res.steps - res.start_step} steps ({res.start_step} -> {res.steps}) in "
          f"{res.wall_s:.1f} s; last loss {res.last.get('loss', float('nan')):.4f}; "
          f"model in {out / 'model.pt'}")
    return 0


def add_train_command(tsub: Any, name: str = "monodepth") -> None:
    """Add ``train monodepth`` to the ``simbench train`` sub-parsers."""
    p = tsub.add_parser(name, help="train the RGB -> depth network of the monodepth detector (resumable)")
    p.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
    p.add_argument("--out", required=True, help="output folder (log, checkpoint, model, card); rerun to resume")
    p.add_argument("--steps", type=positive_int, default=1000, help="total optimiser steps (default 1000)")
    p.add_argument("--batch-size", type=positive_int, default=8, help="crops per step (default 8)")
    p.add_argument("--crop-height", type=positive_int, default=88,
                   help="crop rows at network resolution (default 88: padded like the 120-row frame)")
    p.add_argument("--crop-width", type=positive_int, default=128,
                   help="crop columns at network resolution (default 128: padded like the 160-column frame)")
    p.add_argument("--lr", type=_positive_float, default=1e-3, help="initial learning rate, cosine decay (default 1e-3)")
    p.add_argument("--channels", type=_channels, default=(12, 24, 48, 64, 96, 128),
                   help="encoder widths per stage, comma list (default 12,24,48,64,96,128)")
    p.add_argument("--downsample", type=positive_int, default=4,
                   help="network resolution = camera resolution / N (default 4: 160x120)")
    p.add_argument("--tracks", default=None, help="comma list of tracks to train on (default all in the dataset)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--checkpoint-every", type=positive_int, default=100,
                   help="write checkpoint.pt every N steps (default 100; always at the end)")
    p.add_argument("--view-stride", type=positive_int, default=1,
                   help="use every N-th view of each scene (default 1: all)")
    p.add_argument("--time-limit", type=_positive_float, default=None,
                   help="stop after this many seconds (checkpoint + model at that step; rerun to resume)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=cmd_train_monodepth)
