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


def cmd_run(args: argparse.Namespace) -> int:
    """Run the benchmark and print Table 4."""
    from simbench.config import load_suite
    from simbench.detectors.registry import UnknownDetectorError, get_detector
    from simbench.run import RunConfig, run_benchmark

    suite = load_suite(args.suite)
    tracks = tuple(suite.tracks) if args.track == "all" else (suite.track(args.track).name,)
    out = Path(args.out) if args.out else Path("runs") / f"{args.detector.replace(':', '_')}-{suite.name}"
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a folder")
    try:
        get_detector(args.detector)  # fail before anything is written
    except UnknownDetectorError as exc:
        raise UsageError(str(exc)) from None
    cfg = RunConfig(detector=args.detector, suite=suite, tracks=tracks, scenes=args.scenes,
                    trials=args.trials, seed=args.seed)
    report = run_benchmark(cfg, out, progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(report)
    print(f"results in {out}", file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Table 4 from saved runs (several side by side)."""
    from simbench.records import read_attempts, read_episodes
    from simbench.report import render_comparison, render_report

    runs = {}
    for d in args.runs:
        path = Path(d)
        if not (path / "attempts.parquet").is_file() or not (path / "episodes.parquet").is_file():
            raise UsageError(f"{path} is not a run directory (no attempts.parquet / episodes.parquet)")
        runs[path.name] = (read_attempts(path / "attempts.parquet"), read_episodes(path / "episodes.parquet"))
    if len(runs) == 1:
        (att, eps), = runs.values()
        print(render_report(att, eps, args.format, title=f"simbench — {next(iter(runs))}"))
    else:
        print(render_comparison(runs, args.format))
    return 0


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
    if args.what == "settle":
        from simbench.bench import bench_settle

        print(bench_settle(args.suite, scenes=args.scenes))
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


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``simbench: error: ...``, exit 2), no usage dump."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"simbench: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="simbench",
        description="Benchmark robotic grasp detectors in MuJoCo (Panda + 2F-85, wrist RGB-D).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("run", help="run the benchmark with a detector and print Table 4")
    p.add_argument("--detector", required=True,
                   help="registered name (see `simbench detectors`), an entry point, or module:Class")
    p.add_argument("--suite", default="table4", help="suite name in scenes/ or a path to a suite TOML (default table4)")
    p.add_argument("--track", default="all", help="a track of the suite, or all (default all)")
    p.add_argument("--scenes", type=_positive_int, default=7, help="scenes per track (default 7)")
    p.add_argument("--trials", type=_positive_int, default=1, help="clear-the-table episodes per scene (default 1)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="run seed: layouts and noise (default 0)")
    p.add_argument("--out", default=None, help="run directory (default runs/<detector>-<suite>)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("report", help="Table 4 from saved run directories, side by side")
    p.add_argument("runs", nargs="+", help="run directories")
    p.add_argument("--format", choices=["md", "csv", "tex", "html"], default="md", help="output format (default md)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("scene", help="write rgb.png, depth.png/.npy, scene.xml/.mjb and qpos.npy of one trial")
    p.add_argument("--suite", default="table4", help="suite name in scenes/ or a path to a suite TOML (default table4)")
    p.add_argument("--track", default="transparent", help="track of the suite (default transparent)")
    p.add_argument("--scene", type=_positive_int, default=1, help="scene index, 1-based (default 1)")
    p.add_argument("--trial", type=_nonneg_int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="run seed (default 0)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("bench", help="measured benchmarks: world (timings), settle (layouts), depth (sensor realism)")
    p.add_argument("what", choices=["world", "settle", "depth"], help="what to benchmark")
    p.add_argument("--suite", default="table4", help="suite (default table4)")
    p.add_argument("--track", default="general", help="track (default general)")
    p.add_argument("--scene", type=_positive_int, default=6, help="scene index (default 6, an 8-object scene)")
    p.add_argument("--repeats", type=_positive_int, default=20, help="timed repetitions (default 20)")
    p.add_argument("--scenes", type=_positive_int, default=7, help="scenes per track for 'settle' and 'depth' (default 7)")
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
