"""The ``simbench`` command line.

Every sub-command is one function ``cmd_<name>(args) -> int``; heavy imports happen inside
them so ``simbench --help`` is instant. User errors (bad suite, unknown detector, bad counts)
print one line to stderr and exit 2 before anything is written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from simbench import __version__
from simbench.api.argtypes import nonneg_float as _nonneg_float
from simbench.api.argtypes import nonneg_int as _nonneg_int
from simbench.api.argtypes import positive_int as _positive_int
from simbench.cli.dataset import add_dataset_commands
from simbench.cli.errors import EXIT_USAGE, UsageError
from simbench.cli.results import add_result_commands
from simbench.cli.run import cmd_run
from simbench.cli.train import add_train_commands


def cmd_baseline(args: argparse.Namespace) -> int:
    """Write a regression baseline (format simbench-baseline/2) from run directories, pooled."""
    from simbench.evaluation.gate import GateError, write_baseline

    try:
        baseline = write_baseline([Path(r) for r in args.runs], Path(args.out))
    except GateError as exc:
        raise UsageError(str(exc)) from None
    counts = "; ".join(f"{t} {c['successes']}/{c['attempts']} successes, {c['cleared']}/{c['episodes']} cleared, "
                       f"{c['placed']}/{c['objects']} placed" for t, c in baseline["tracks"].items())
    print(f"baseline {args.out}: {counts}")
    diverged = sum(c["sim_error_episodes"] for c in baseline["tracks"].values())
    if diverged:  # check fails every run with a sim_error, so a rerun of this configuration may not pass
        print(f"note: the baseline runs have {diverged} sim_error episode(s)", file=sys.stderr)
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    """Report what this machine can run, with a fix for each failure."""
    from simbench.cli.doctor import doctor

    report, status = doctor()
    print(report)
    return status


def cmd_serve_detector(args: argparse.Namespace) -> int:
    """Serve a detector until killed (one instance per connection)."""
    from simbench.protocol.host import main as serve_main

    return serve_main([args.spec] + (["--listen", args.listen] if args.listen else []))


def cmd_check(args: argparse.Namespace) -> int:
    """CI gate: exit 1 with a one-line reason on a significant drop in success rate, attempts per
    episode, completion or declutter, on any sim_error, or on an incomplete run."""
    from simbench.evaluation.gate import GateError, check_run, config_note

    try:
        result = check_run(Path(args.run), Path(args.baseline), alpha=args.alpha, require_sealed=args.require_sealed,
                           allow_suite_change=args.allow_suite_change)
        note = config_note(Path(args.run), Path(args.baseline))
    except GateError as exc:
        raise UsageError(str(exc)) from None
    for line in result.lines:
        print(line)
    if note:
        print(note)
    if args.summary:  # markdown for a CI job summary ($GITHUB_STEP_SUMMARY)
        verdict = "FAIL" if result.failed else "pass"
        rows = [f"| {ln.split(' ', 1)[0]} | {ln.split(' ', 1)[1]} |" for ln in result.lines]
        text = "\n".join([f"## simbench check: {verdict}", "", result.reason, "", "| | test |", "|---|---|", *rows]
                          + (["", note] if note else [])) + "\n"
        with open(args.summary, "a") as fh:
            fh.write(text)
    if result.failed:
        print(f"simbench check: FAIL: {result.reason}", file=sys.stderr)
        return 1
    print(f"simbench check: pass: {result.reason}")
    return 0


def cmd_scene(args: argparse.Namespace) -> int:
    """Write one trial's wrist frame and model files to a folder."""
    from simbench.harness.scene_export import export_scene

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
        from simbench.bench.frames import bench_world

        print(bench_world(args.suite, args.track, args.scene, repeats=args.repeats or 20))
        return 0
    if args.what == "settle":
        from simbench.bench.frames import bench_settle

        print(bench_settle(args.suite, scenes=args.scenes or 7))
        return 0
    if args.what == "depth":
        from simbench.bench.frames import bench_depth

        print(bench_depth(args.suite, scenes=args.scenes or 7))
        return 0
    if args.what == "detect":
        from simbench.api.registry import split_specs
        from simbench.bench.frames import bench_detect

        print(bench_detect(args.suite, split_specs(args.detector), scenes=args.scenes or 3,
                           repeats=args.repeats or 3, sealed=args.sealed))
        return 0
    if args.what == "attempt":
        from simbench.bench.attempt import bench_attempt

        tracks = None if args.track == "all" else (args.track,)
        print(bench_attempt(args.suite, args.detector, tracks, scenes=args.scenes or 2, trials=args.trials,
                            seed=args.seed))
        return 0
    if args.what == "run":
        from simbench.bench.run import bench_run

        backends = tuple(b for b in args.backends.split(",") if b)
        unknown = [b for b in backends if b not in ("local", "ray")]
        if unknown or not backends:
            raise UsageError(f"--backends: expected a comma list of local, ray; got {args.backends!r}")
        print(bench_run(args.suite, args.detector, args.track, scenes=args.scenes or 2, trials=args.trials,
                        workers=args.workers or os.cpu_count() or 1, backends=backends,
                        repeats=args.repeats or 1))
        return 0
    raise UsageError(f"unknown benchmark {args.what!r}")


def cmd_detectors(args: argparse.Namespace) -> int:
    """List the registered detectors, or one detector's options."""
    from simbench.api.registry import UnknownDetectorError, builtin_summaries, detector_factory, list_plugins

    if args.name:
        import dataclasses

        from simbench.api.config import config_docs

        try:
            factory = detector_factory(args.name)
        except UnknownDetectorError as exc:
            raise UsageError(str(exc)) from None
        config = getattr(factory, "Config", None)
        if not dataclasses.is_dataclass(config):
            print(f"{args.name}: no typed options (its keyword arguments are passed through)")
            return 0
        for key, kind, default, doc in config_docs(config):  # type: ignore[arg-type]
            print(f"{key:<24} {kind:<18} {default!r:<14} {doc}")
        return 0
    # Built-ins from the registry table (no detector module, torch or MuJoCo is imported),
    # then installed plug-ins, which are loaded to read their docstrings.
    builtins = builtin_summaries()
    plugins = [row for row in list_plugins() if row[0] not in dict(builtins)]
    for name, description in builtins + plugins:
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
    parser.add_argument("--version", action="version", version=f"simbench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("run", help="run the benchmark with a detector and print Table 4")
    p.add_argument("--detector", default=None,
                   help="registered name (see `simbench detectors`), an entry point, or module:Class (required "
                        "unless --resume)")
    p.add_argument("--suite", default=None, help="suite name in simbench/scenes/ or a path to a suite TOML (default table4)")
    p.add_argument("--track", default=None, help="a track of the suite, or all (default all)")
    p.add_argument("--scenes", type=_positive_int, default=None, help="scenes per track (default 7)")
    p.add_argument("--trials", type=_positive_int, default=None, help="clear-the-table episodes per scene (default 1)")
    p.add_argument("--seed", type=_nonneg_int, default=None, help="run seed: layouts and noise (default 0)")
    p.add_argument("--out", default=None, help="run directory (default runs/<detector>-<suite>); rerunning into "
                                               "it plays only the episodes not done yet")
    p.add_argument("--resume", action="store_true",
                   help="resume the run in --out with its saved configuration (flags given must match it)")
    p.add_argument("--workers", type=_positive_int, default=None,
                   help=f"worker processes (default: the CPU count, {os.cpu_count()})")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local: a process pool on this machine (default); ray: Ray actors")
    p.add_argument("--ray-address", default=None,
                   help="Ray cluster address for --backend ray (default: start a local Ray)")
    p.add_argument("--detect-timeout", type=_nonneg_float, default=None,
                   help="seconds a detect() call may take before it is a detector_error (default 30; 0 = no limit)")
    p.add_argument("--no-thumbnails", dest="thumbnails", action="store_false",
                   help="do not keep thumbnails/<track>-sNN-tNN-aNN.jpg per attempt (the frame the detector saw and "
                        "the grasp executed, ~6 kB each; report.html's failure gallery shows them)")
    p.add_argument("--video", nargs="?", const="all", default=None, choices=["all", "failures"],
                   help="write videos/<track>-sceneNN-trialNN.mp4 per episode: wrist and outside views, outcomes; "
                        "'--video failures' keeps only episodes with a failed attempt")
    p.add_argument("--sealed", action="store_true",
                   help="run the detector in its own fresh interpreter behind the detector protocol, so it "
                        "provably sees only the frame (docs/protocol.md); privileged detectors refuse")
    p.set_defaults(func=cmd_run, renders=True)

    p = sub.add_parser("doctor", help="check this machine: versions, CPUs, which offscreen GL backend renders "
                                      "(egl, osmesa) and how fast, where assets and caches are; a fix per failure")
    p.set_defaults(func=cmd_doctor)

    p = sub.add_parser("serve-detector", help="serve a detector over the detector protocol (for exec:/remote:)")
    p.add_argument("spec", help="a registered name, NAME[key=value;...], or module:Class")
    p.add_argument("--listen", default=None,
                   help="unix:/path or tcp:HOST:PORT (default $SIMBENCH_DETECTOR_ADDRESS, set by exec:)")
    p.set_defaults(func=cmd_serve_detector)

    p = sub.add_parser("baseline", help="write a regression baseline (per track: successes, counted attempts, "
                                        "episodes, cleared, placed, objects, sim_error episodes) from a run, "
                                        "or several runs of one configuration with other seeds, pooled")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories (only their seeds may differ)")
    p.add_argument("--out", required=True, help="baseline JSON file to write (e.g. simbench/baselines/NAME.json)")
    p.set_defaults(func=cmd_baseline)

    p = sub.add_parser("check", help="CI regression gate: exit 1 when, on a track, a run's success rate, "
                                     "counted attempts per episode, completion or declutter is significantly "
                                     "below a baseline's (one-sided, Bonferroni over 4 tests x tracks), or "
                                     "the run has a sim_error or failed or missing episodes")
    p.add_argument("run", help="run directory")
    p.add_argument("--baseline", required=True,
                   help="baseline JSON written by `simbench baseline`, or a packaged one by name (antipodal-ci)")
    p.add_argument("--alpha", type=float, default=0.05,
                   help="false-alarm level of the whole gate, split over the tracks (default 0.05)")
    p.add_argument("--summary", default=None, metavar="FILE",
                   help="also append the verdict and the per-test table as markdown to FILE "
                        "(e.g. $GITHUB_STEP_SUMMARY)")
    p.add_argument("--allow-suite-change", action="store_true",
                   help="compare a run whose suite content differs from the baseline's (a note is printed)")
    p.add_argument("--require-sealed", action="store_true",
                   help="also fail unless the detector ran sealed (--sealed, exec: or remote:) in every session")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("scene", help="write rgb.png, depth.png/.npy, scene.xml/.mjb and qpos.npy of one trial")
    p.add_argument("--suite", default="table4", help="suite name in simbench/scenes/ or a path to a suite TOML (default table4)")
    p.add_argument("--track", default="transparent", help="track of the suite (default transparent)")
    p.add_argument("--scene", type=_positive_int, default=1, help="scene index, 1-based (default 1)")
    p.add_argument("--trial", type=_nonneg_int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="run seed (default 0)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.set_defaults(func=cmd_scene, renders=True)

    p = sub.add_parser("bench", help="measured benchmarks: world (timings), settle (layouts), depth (sensor realism), "
                                     "run (episodes/s by workers and backend), attempt (cost per phase)")
    p.add_argument("what", choices=["world", "settle", "depth", "run", "detect", "attempt"], help="what to benchmark")
    p.add_argument("--suite", default="table4", help="suite (default table4)")
    p.add_argument("--track", default="general", help="track (default general)")
    p.add_argument("--scene", type=_positive_int, default=6, help="scene index (default 6, an 8-object scene)")
    p.add_argument("--repeats", type=_positive_int, default=None,
                   help="timed repetitions (default 20 for 'world', 3 calls per frame for 'detect', "
                        "1 interleaved round for 'run')")
    p.add_argument("--scenes", type=_positive_int, default=None,
                   help="scenes per track for 'settle' and 'depth' (default 7), 'run' and 'attempt' (default 2)")
    p.add_argument("--detector", default="antipodal",
                   help="detector for 'run' and 'attempt', comma list for 'detect' (default antipodal)")
    p.add_argument("--trials", type=_positive_int, default=2, help="trials per scene for 'run' and 'attempt' (default 2)")
    p.add_argument("--seed", type=int, default=0, help="episode seed for 'attempt' (default 0)")
    p.add_argument("--sealed", action="store_true",
                   help="'detect': also time each detector sealed, and the protocol's own round trip")
    p.add_argument("--workers", type=_positive_int, default=None,
                   help="W of 'run': 1 worker vs W (default: the CPU count)")
    p.add_argument("--backends", default="local,ray", help="backends 'run' compares at W workers (default local,ray)")
    p.set_defaults(func=cmd_bench, renders=True)

    p = sub.add_parser("detectors", help="list registered detectors, one line each; with NAME, its options")
    p.add_argument("name", nargs="?", default=None,
                   help="a detector: print its options (NAME[key=value;...]) with type, default and doc")
    p.set_defaults(func=cmd_detectors)
    add_result_commands(sub)
    add_dataset_commands(sub)
    add_train_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from simbench.world.suite import SuiteError

    try:
        if getattr(args, "renders", False):
            from simbench.gl import GLUnavailable, ensure_renders
            try:
                ensure_renders()
            except GLUnavailable as exc:
                raise UsageError(str(exc)) from None
        return int(args.func(args) or 0)
    except (UsageError, SuiteError) as exc:
        print(f"simbench: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

