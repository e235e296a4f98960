"""Commands that read finished runs: ``report``, ``compare``, ``replay`` and ``view``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from simbench.api.argtypes import nonneg_int as _nonneg_int
from simbench.api.argtypes import positive_int as _positive_int
from simbench.cli.errors import UsageError

__all__ = ["add_result_commands"]


def cmd_report(args: argparse.Namespace) -> int:
    """Table 4 from saved runs (several side by side)."""
    from simbench.evaluation.gate import sealed_run
    from simbench.evaluation.report import PRIVILEGED_LABEL, SEALED_LABEL, render_comparison, render_report
    from simbench.evaluation.tables import read_attempts, read_episodes

    runs, privileged, sealed = {}, {}, {}
    for d in args.runs:
        path = Path(d)
        if not (path / "attempts.parquet").is_file() or not (path / "episodes.parquet").is_file():
            raise UsageError(f"{path} is not a run directory (no attempts.parquet / episodes.parquet)")
        manifest = json.loads((path / "manifest.json").read_text()) if (path / "manifest.json").is_file() else {}
        privileged[path.name] = bool(manifest.get("detector_info", {}).get("needs_privileged", False))
        sealed[path.name] = sealed_run(manifest)
        label = path.name + (" (privileged)" if privileged[path.name] and len(args.runs) > 1 else "") + (
            " (sealed)" if sealed[path.name] and len(args.runs) > 1 else "")
        runs[label] = (read_attempts(path / "attempts.parquet"), read_episodes(path / "episodes.parquet"))
    if args.format == "html":
        from simbench.evaluation.compare import CompareError, compare_runs
        from simbench.evaluation.html_report import render_html_report

        comparisons = []
        for other in args.runs[1:]:  # every run that pairs with the first: a paired-difference figure
            try:
                comparisons.append(compare_runs(Path(args.runs[0]), Path(other)))
            except CompareError:
                pass
        name = Path(args.runs[0]).name
        title = (f"simbench — {name}" + (PRIVILEGED_LABEL if privileged[name] else "") + (
            SEALED_LABEL if sealed[name] else "")) if len(runs) == 1 else "simbench — " + ", ".join(runs)
        print(render_html_report(runs, title, comparisons, run_dirs=dict(zip(runs, map(Path, args.runs)))), end="")
    elif len(runs) == 1:
        (att, eps), = runs.values()
        name = Path(args.runs[0]).name
        title = f"simbench — {name}" + (PRIVILEGED_LABEL if privileged[name] else "") + (
            SEALED_LABEL if sealed[name] else "")
        print(render_report(att, eps, args.format, title=title))
    else:
        print(render_comparison(runs, args.format))
    return 0



def cmd_replay(args: argparse.Namespace) -> int:
    """Re-simulate one recorded episode; exit 1 when its outcomes differ from the recorded ones."""
    from simbench.runtime.replay import ReplayError, replay_episode

    try:
        r = replay_episode(Path(args.run), args.track, args.scene, args.trial,
                           video=Path(args.video) if args.video else None, attempt=args.attempt)
    except ReplayError as exc:
        raise UsageError(str(exc)) from None
    what = f"{args.track} scene {args.scene} trial {args.trial}"
    outcomes = " ".join(o for _, o, _ in r.replayed)
    if r.video:
        print(f"video: {r.video}")
    if r.identical:
        print(f"replay {what}: {len(r.replayed)} attempts, identical to the recorded ones: {outcomes}")
        return 0
    print(f"replay {what}: differs from the recorded episode: " + "; ".join(r.differences))
    if r.machine:
        print(f"the run was {r.machine}: float kernels differ across CPUs, so episodes diverge "
              "there without any change of code or weights (compare such runs with simbench compare)")
    return 1



def cmd_view(args: argparse.Namespace) -> int:
    """Play an episode in mujoco.viewer, or record it (--record) where there is no display."""
    from simbench.harness.viewer import NoDisplay, record_episode, view_episode

    if args.record:
        path = record_episode(args.suite, args.track, args.scene, args.trial, args.seed, args.detector,
                              Path(args.record))
        print(f"video: {path}")
        return 0
    try:
        view_episode(args.suite, args.track, args.scene, args.trial, args.seed, args.detector, hold=not args.close)
    except NoDisplay as exc:
        raise UsageError(str(exc)) from None
    return 0



def cmd_compare(args: argparse.Namespace) -> int:
    """Paired B - A differences per track; with --fail-if-worse, exit 1 when B is significantly worse."""
    from simbench.evaluation.compare import CompareError, compare_runs, render_comparison, worse_reasons

    try:
        comp = compare_runs(Path(args.run_a), Path(args.run_b), alpha=args.alpha, resamples=args.resamples,
                            seed=args.seed)
    except CompareError as exc:
        raise UsageError(str(exc)) from None
    print(render_comparison(comp))
    if args.fail_if_worse:
        reasons = worse_reasons(comp)
        if reasons:
            more = f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""
            print(f"simbench compare: FAIL: B is worse than A: {reasons[0]}{more}", file=sys.stderr)
            return 1
        print(f"simbench compare: pass: B is not significantly worse than A on any track at alpha {args.alpha:g}")
    return 0


def add_result_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """The ``report``, ``compare``, ``replay`` and ``view`` sub-commands."""
    p = sub.add_parser("report", help="Table 4 from saved run directories, side by side")
    p.add_argument("runs", nargs="+", help="run directories")
    p.add_argument("--format", choices=["md", "csv", "tex", "html"], default="md",
                   help="output format (default md); html: one self-contained page with the tables, the figures "
                        "and, for runs that pair with the first, paired-difference figures")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("compare", help="paired comparison of two runs of one suite: B - A per track with "
                                       "paired-bootstrap intervals, McNemar on cleared episodes")
    p.add_argument("run_a", metavar="RUN_A", help="run directory A (the reference)")
    p.add_argument("run_b", metavar="RUN_B", help="run directory B (the candidate)")
    p.add_argument("--fail-if-worse", action="store_true",
                   help="exit 1 when on any track B is significantly worse than A: a rate's one-sided "
                        "paired-bootstrap bound, or McNemar with fewer B-only clears, at alpha / (4 x tracks) "
                        "(Bonferroni: an unchanged detector fails with chance <= alpha)")
    p.add_argument("--alpha", type=float, default=0.05,
                   help="printed intervals are at level 1 - alpha; --fail-if-worse splits alpha over its "
                        "tests (default 0.05)")
    p.add_argument("--resamples", type=_positive_int, default=2000, help="bootstrap resamples (default 2000)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="bootstrap seed (default 0)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("replay", help="play one recorded episode again from its seeds, with the run's detector; "
                                      "check its outcomes against the recorded ones, optionally as a video")
    p.add_argument("run", help="run directory")
    p.add_argument("--track", required=True, help="track of the episode")
    p.add_argument("--scene", type=_positive_int, required=True, help="scene index (1-based)")
    p.add_argument("--trial", type=_nonneg_int, required=True, help="trial index (0-based)")
    p.add_argument("--attempt", type=_positive_int, default=None, help="film only this attempt (the episode is "
                                                                       "still played from its start)")
    p.add_argument("--video", default=None, help="write the replay as this MP4 (wrist | outside view)")
    p.set_defaults(func=cmd_replay, renders=True)

    p = sub.add_parser("view", help="watch an episode in MuJoCo's viewer (needs a display), or --record it")
    p.add_argument("--suite", default="table4", help="suite (default table4)")
    p.add_argument("--track", default="general", help="track (default general)")
    p.add_argument("--scene", type=_positive_int, default=1, help="scene index (default 1)")
    p.add_argument("--trial", type=_nonneg_int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    p.add_argument("--detector", default="oracle", help="detector (default oracle)")
    p.add_argument("--record", default=None, help="write the episode as this MP4 instead (works without a display)")
    p.add_argument("--close", action="store_true", help="close the viewer when the episode ends")
    p.set_defaults(func=cmd_view, renders=True)

