"""``simbench train locnet`` (hooked in by ``simbench.detectors.ga_grasp.cli._TRAIN_COMMAND_MODULES``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from simbench.api.argtypes import positive_int, train_paths_error
from simbench.api.argtypes import usage_error as _usage

__all__ = ["add_train_command", "cmd_train_locnet"]


def cmd_train_locnet(args: argparse.Namespace) -> int:
    """Train (or resume), evaluate on the test split, write ``model.pt`` + ``model_card.md``."""
    import torch

    from simbench.detectors.locnet.card import model_card
    from simbench.detectors.locnet.data import LocNetViews
    from simbench.detectors.locnet.evaluate import evaluate
    from simbench.detectors.locnet.train import train

    data, out = Path(args.data), Path(args.out)
    if why := train_paths_error(data, out):
        return _usage(why)
    if not 0 < args.lr < 1:
        return _usage(f"--lr must be in (0, 1), got {args.lr}")
    torch.set_num_threads(args.threads)
    log = None if args.quiet else (lambda s: print(s, flush=True))
    try:
        res = train(data, out, steps=args.steps, batch_size=args.batch_size, lr=args.lr,
                    seed=args.seed, pixels_per_view=args.pixels, checkpoint_every=args.checkpoint_every,
                    cache_dir=args.cache, log=log)
    except ValueError as exc:
        return _usage(str(exc))
    from simbench.detectors.locnet.detector import load_locnet

    model = load_locnet(out / "model.pt")
    test = train_m = None
    if args.eval_views > 0:
        try:
            test = evaluate(model, LocNetViews(data, "test", args.cache), args.eval_views)
        except ValueError:
            test = None  # no complete test scene yet
        train_m = evaluate(model, LocNetViews(data, "train", args.cache), args.eval_views)
    ck = torch.load(out / "checkpoint.pt", map_location="cpu", weights_only=False)
    (out / "model_card.md").write_text(model_card(
        data, ck["config"], ck["settings"], res.steps, res.wall_total_s, res.n_views,
        res.n_params, out / "train_log.csv", test, train_m))
    print(f"trained {res.steps - res.start_step} steps ({res.start_step} -> {res.steps}) in "
          f"{res.wall_s:.1f} s; last loss {res.last.get('loss', float('nan')):.4f}; "
          f"test {test}; model in {out / 'model.pt'}")
    return 0


def _unit_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def add_train_command(tsub: Any, name: str = "locnet") -> None:
    """Add ``train locnet`` to the ``simbench train`` sub-parsers."""
    p = tsub.add_parser(name, help="train LocNet + ViewAngleNet on a dataset's "
                        "train split (resumable)")
    p.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
    p.add_argument("--out", required=True, help="output folder (log, checkpoint, model, card); rerun to resume")
    p.add_argument("--steps", type=positive_int, default=600, help="total optimiser steps (default 600)")
    p.add_argument("--batch-size", type=positive_int, default=8, help="views per step (default 8)")
    p.add_argument("--lr", type=_unit_float, default=1e-3,
                   help="initial learning rate, cosine decay (default 1e-3, Chu et al.'s initial lr)")
    p.add_argument("--pixels", type=positive_int, default=64,
                   help="labelled pixels per view for the view-angle loss (default 64)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--cache", default=None, help="folder for preprocessed views (default: memory only)")
    p.add_argument("--eval-views", type=int, default=64,
                   help="views of the test (and train) split evaluated for the card (default 64; 0 = none)")
    p.add_argument("--checkpoint-every", type=positive_int, default=50,
                   help="write checkpoint.pt every N steps (default 50; always at the end)")
    p.add_argument("--quiet", action="store_true", help="no per-step lines")
    p.set_defaults(func=cmd_train_locnet)
