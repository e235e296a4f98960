"""``simbench dataset generate`` and ``simbench eval-ap`` (added to the main parser)."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from simbench.api.argtypes import positive_int as _positive_int
from simbench.api.argtypes import usage_error as _usage

__all__ = ["add_dataset_commands"]


def cmd_dataset_generate(args: argparse.Namespace) -> int:
    """Generate (or resume) a grasp dataset: settled scenes, labels, rendered views."""
    from simbench.dataset.generate import GenerateConfig, generate
    from simbench.dataset.labels import LabelParams
    from simbench.world.suite import load_suite

    suite = load_suite(args.suite)
    tracks = tuple(suite.tracks) if args.track == "all" else (suite.track(args.track).name,)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        return _usage(f"--out {out} is a file, not a folder")
    cfg = GenerateConfig(
        suite=args.suite, tracks=tracks,
        scenes=tuple(range(args.first_scene, args.first_scene + args.scenes)),
        views=args.views, width=args.width, height=args.height, seed=args.seed,
        test_fraction=args.test_fraction,
        params=LabelParams(voxel=args.label_voxel, n_views=args.label_views, n_angles=args.label_angles))
    try:
        summary = generate(cfg, out, workers=args.workers or os.cpu_count() or 1)
    except ValueError as exc:
        return _usage(str(exc))
    print(f"{summary['views']} views of {summary['scenes']} scenes in {summary['wall_s']:.1f} s "
          f"with {summary['workers']} workers: {summary['views_per_s']:.3f} views/s overall "
          f"(labels {summary['label_s']:.1f} s of worker time; rendering alone "
          f"{summary['render_views_per_s']:.2f} views/s per worker)")
    print(f"dataset in {out} (split in {out / 'split.json'})")
    return 0


def cmd_eval_ap(args: argparse.Namespace) -> int:
    """GraspNet AP of detectors on a dataset split, printed in the layout of GA-Grasp Table 1."""
    from simbench.api.config import DetectorConfigError
    from simbench.api.registry import UnknownDetectorError, split_specs
    from simbench.api.weights import MissingWeightsError
    from simbench.evaluation.ap import evaluate_dataset, format_table

    root = Path(args.data)
    if not (root / "meta.json").is_file():
        return _usage(f"{root} is not a simbench dataset (no meta.json)")
    tracks = None if args.track == "all" else (args.track,)
    results: list[Any] = []
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if args.verbose else None
    for name in split_specs(args.detector):
        try:
            results += evaluate_dataset(name, root, split=args.split, tracks=tracks,
                                        max_scenes=args.max_scenes, max_views=args.max_views,
                                        top_k=args.top_k, per_object=args.per_object,
                                        detect_timeout=args.detect_timeout or None,
                                        width_margin=args.width_margin, log=log)
        except (UnknownDetectorError, DetectorConfigError, MissingWeightsError) as exc:
            return _usage(str(exc))
        except KeyError as exc:
            return _usage(f"no such track or split in {root}: {exc}")
    empty = sorted({r.track for r in results if r.views == 0})
    if empty or not results:
        return _usage(f"no views in split {args.split!r} of {', '.join(empty) or 'any track'} in {root}; "
                      f"it has {_split_summary(root)}")
    print(format_table(results), end="")
    if args.out:
        rows = [{"detector": r.detector, "track": r.track, "views": r.views, "AP": r.ap(),
                 "AP_0.8": r.ap(0.8), "AP_0.4": r.ap(0.4), "detect_s": r.detect_s,
                 "detector_errors": r.errors, **r.stats, "view_AP": [round(a, 4) for a in r.view_aps()]}
                for r in results]
        Path(args.out).write_text(json.dumps(rows, indent=1))
    return 0


def _split_summary(root: Path) -> str:
    """``transparent train 101-140, test 141-150; general ...`` from a dataset's split.json."""
    info = json.loads((root / "split.json").read_text()) if (root / "split.json").is_file() else {}
    parts = []
    for track, splits in info.items():
        if not isinstance(splits, dict):
            continue
        ranges = [f"{name} {min(s)}-{max(s)}" if s else f"{name} none" for name, s in splits.items()]
        parts.append(f"{track} " + ", ".join(ranges))
    return "; ".join(parts) or "no split.json"


def add_dataset_commands(sub: Any) -> None:
    """Register ``dataset generate`` and ``eval-ap`` on the main parser's sub-parsers."""
    p = sub.add_parser("dataset", help="offline grasp datasets: `dataset generate` renders views with "
                                       "GraspNet-style labels")
    dsub = p.add_subparsers(dest="dataset_command", required=True, metavar="ACTION",
                            parser_class=type(p))
    g = dsub.add_parser("generate", help="settle scenes, label grasps, render V views each (resumable)")
    g.add_argument("--suite", default="table4", help="suite name in simbench/scenes/ or a TOML path (default table4)")
    g.add_argument("--track", default="all", help="a track of the suite, or all (default all)")
    g.add_argument("--scenes", type=_positive_int, default=50, help="scenes per track (default 50)")
    g.add_argument("--first-scene", type=_positive_int, default=101,
                   help="first scene index (default 101: disjoint from the benchmark's scenes 1..100)")
    g.add_argument("--views", type=_positive_int, default=16, help="camera views per scene (default 16)")
    g.add_argument("--out", required=True, help="dataset folder (created; rerun to resume)")
    g.add_argument("--width", type=_positive_int, default=640, help="image width (default 640)")
    g.add_argument("--height", type=_positive_int, default=480, help="image height (default 480)")
    g.add_argument("--seed", type=int, default=0, help="layout / view / noise seed (default 0)")
    g.add_argument("--workers", type=_positive_int, default=None,
                   help=f"worker processes, one scene each (default the CPU count, {os.cpu_count()})")
    g.add_argument("--test-fraction", type=float, default=0.2,
                   help="last fraction of the scene indices that is the test split (default 0.2)")
    g.add_argument("--label-voxel", type=float, default=0.015, help="grasp-point voxel size, m (default 0.015)")
    g.add_argument("--label-views", type=_positive_int, default=24,
                   help="approach views per grasp point (default 24; GraspNet 300)")
    g.add_argument("--label-angles", type=_positive_int, default=12, help="in-plane angles (default 12)")
    g.set_defaults(func=cmd_dataset_generate, renders=True)

    p = sub.add_parser("eval-ap", help="GraspNet AP / AP_0.8 / AP_0.4 of detectors on a dataset, per track")
    p.add_argument("--detector", required=True,
                   help="comma list of detectors: registered names, module:Class, or the references "
                        "labels (ground truth) and random")
    p.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
    p.add_argument("--split", default="test", choices=["train", "test", "all"], help="split (default test)")
    p.add_argument("--track", default="all", help="a track, or all (default all)")
    p.add_argument("--max-scenes", type=_positive_int, default=None, help="first N scenes of the split per track")
    p.add_argument("--max-views", type=_positive_int, default=None, help="first N views per scene")
    p.add_argument("--top-k", type=_positive_int, default=50, help="grasps scored per view (default 50)")
    p.add_argument("--per-object", type=int, default=10,
                   help="most grasps per object among the top k (default 10, GraspNet; 0 = no cap)")
    p.add_argument("--detect-timeout", type=float, default=60.0,
                   help="seconds per detect() call (default 60; 0 = no limit)")
    p.add_argument("--width-margin", type=float, default=0.0,
                   help="metres added to every predicted width (default 0, GraspNet: the width is the "
                        "finger opening; 0.02 = the simbench executor's pre-shape)")
    p.add_argument("--out", default=None, help="also write the numbers as JSON here")
    p.add_argument("--verbose", action="store_true", help="per-scene progress on stderr")
    p.set_defaults(func=cmd_eval_ap)
