"""``simbench run``: flags -> run configuration -> one checked detector build -> the run."""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

from simbench.cli.errors import UsageError

__all__ = ["cmd_run"]


def _run_config(args: argparse.Namespace, out: Path | None):  # -> RunConfig
    """The run configuration from the flags; with --resume, the manifest fills the rest."""
    from simbench.runtime.run import (
        MANIFEST,
        ConfigMismatchError,
        RunConfig,
        config_from_manifest,
        load_manifest,
    )
    from simbench.world.suite import load_suite

    base = None
    if args.resume:
        if out is None:
            raise UsageError("--resume needs --out DIR (the run to resume)")
        manifest = load_manifest(out)
        if manifest is None:
            raise UsageError(f"nothing to resume: {out} has no readable {MANIFEST}")
        try:
            base = config_from_manifest(manifest)
        except ConfigMismatchError as exc:
            raise UsageError(str(exc)) from None
    elif args.detector is None:
        raise UsageError("--detector is required (or --resume --out DIR)")
    if args.suite is not None or base is None:
        suite = load_suite(args.suite or "table4")
        suite_toml = Path(suite.source).read_text() if suite.source and Path(suite.source).is_file() else ""
    else:
        suite, suite_toml = base.suite, base.suite_toml
    track = args.track or ("all" if base is None else None)
    if track is None:
        tracks = base.tracks
    else:
        tracks = tuple(suite.tracks) if track == "all" else (suite.track(track).name,)
    pick = lambda flag, field, default: flag if flag is not None else (getattr(base, field) if base else default)
    timeout = args.detect_timeout if args.detect_timeout is not None else (
        base.detect_timeout if base else 30.0)
    return RunConfig(detector=args.detector or base.detector, suite=suite, tracks=tracks,
                     scenes=pick(args.scenes, "scenes", 7), trials=pick(args.trials, "trials", 1),
                     seed=pick(args.seed, "seed", 0), detect_timeout=timeout or None, suite_toml=suite_toml)



def cmd_run(args: argparse.Namespace) -> int:
    """Run the benchmark and print Table 4."""
    from simbench.api.config import DetectorConfigError
    from simbench.api.registry import UnknownDetectorError
    from simbench.runtime.probe import describe_detector
    from simbench.runtime.progress import make_progress
    from simbench.runtime.run import (
        ConfigMismatchError,
        RunOptions,
        check_resumable,
        run_benchmark,
    )
    from simbench.runtime.scheduler import RunError, ray_available
    from simbench.runtime.store import StoreError

    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a folder")
    cfg = _run_config(args, out)
    if out is None:
        safe = re.sub(r"[^A-Za-z0-9_.=-]+", "_", cfg.detector).strip("_")  # "a:B[w=x/y]" -> one name
        out = Path("runs") / f"{safe}-{cfg.suite.name}"
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {out} is a file, not a folder")
    try:
        detector = describe_detector(cfg.detector, args.sealed)  # fail before anything is written
    except (UnknownDetectorError, DetectorConfigError) as exc:
        raise UsageError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - e.g. missing weights: one line, nothing written
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UsageError(f"detector {cfg.detector!r} could not be created: {first}") from None
    cfg = detector.apply(cfg)
    try:
        check_resumable(cfg, out)
    except ConfigMismatchError as exc:
        raise UsageError(str(exc)) from None
    if args.backend == "ray" and not ray_available():
        raise UsageError("--backend ray needs Ray: pip install 'simbench[ray]'")
    if args.ray_address and args.backend != "ray":
        raise UsageError("--ray-address needs --backend ray")
    opts = RunOptions(workers=args.workers or os.cpu_count() or 1, backend=args.backend,
                      ray_address=args.ray_address, video=args.video is not None,
                      video_failures_only=args.video == "failures", sealed=args.sealed,
                      thumbnails=args.thumbnails)
    try:
        result = run_benchmark(cfg, out, progress=make_progress(sys.stderr), options=opts, detector=detector)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    except RunError as exc:
        print(f"simbench: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"simbench: interrupted; finished episodes are kept: simbench run --resume --out {out}",
              file=sys.stderr)
        return 130
    print(result.report)
    print(f"{result.finished}/{result.total} episodes; {result.health}", file=sys.stderr)
    print(f"results in {out}", file=sys.stderr)
    return 0
