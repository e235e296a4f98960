"""The ``simbench`` command line.

Every sub-command is one function ``cmd_<name>(args) -> int``; heavy imports happen inside
them so ``simbench --help`` is instant. User errors (bad suite, unknown detector, bad counts)
print one line to stderr and exit 2 before anything is written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_USAGE = 2


class UsageError(Exception):
    """A user mistake reported as one line with exit code 2."""


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def cmd_scene(args: argparse.Namespace) -> int:
    """Write one trial's wrist frame and model files to a folder."""
    from simbench.scene_export import export_scene

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a folder")
    files = export_scene(args.suite, args.track, args.scene, args.trial, args.seed, out)
    for f in files:
        print(f)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Benchmarks that back the performance notes (``bench world``)."""
    if args.what == "world":
        from simbench.bench import bench_world

        print(bench_world(args.suite, args.track, args.scene, repeats=args.repeats))
        return 0
    if args.what == "depth":
        from simbench.bench import bench_depth

        print(bench_depth(args.suite, scenes=args.scenes))
        return 0
    raise UsageError(f"unknown benchmark {args.what!r}")


def cmd_detectors(args: argparse.Namespace) -> int:
    """List the registered detectors."""
    from simbench.detectors.registry import list_detectors

    for name, description in list_detectors():
        print(f"{name:<14} {description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="simbench",
        description="Benchmark robotic grasp detectors in MuJoCo (Panda + 2F-85, wrist RGB-D).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("scene", help="write rgb.png, depth.png/.npy, scene.xml/.mjb and qpos.npy of one trial")
    p.add_argument("--suite", default="table4", help="suite name in scenes/ or a path to a suite TOML (default table4)")
    p.add_argument("--track", default="transparent", help="track of the suite (default transparent)")
    p.add_argument("--scene", type=_positive_int, default=1, help="scene index, 1-based (default 1)")
    p.add_argument("--trial", type=_nonneg_int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="run seed (default 0)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("bench", help="measured benchmarks: world (timings), depth (sensor realism)")
    p.add_argument("what", choices=["world", "depth"], help="what to benchmark")
    p.add_argument("--suite", default="table4", help="suite (default table4)")
    p.add_argument("--track", default="general", help="track (default general)")
    p.add_argument("--scene", type=_positive_int, default=6, help="scene index (default 6, an 8-object scene)")
    p.add_argument("--repeats", type=_positive_int, default=20, help="timed repetitions (default 20)")
    p.add_argument("--scenes", type=_positive_int, default=7, help="scenes per track for 'depth' (default 7)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("detectors", help="list registered detectors, one line each")
    p.set_defaults(func=cmd_detectors)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from simbench.config import SuiteError

    try:
        return int(args.func(args) or 0)
    except (UsageError, SuiteError) as exc:
        print(f"simbench: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
