"""``simbench run``: episodes of a suite with one detector, written to a run directory.

Run directory (DESIGN §3): ``manifest.json`` (configuration, seeds, versions, git revision,
machine), ``attempts.parquet``, ``episodes.parquet``, ``report.md``, ``table4.csv``,
``table4.tex``. Episodes run in one process here, scene by scene, so each scene's model is
built once and reused by its trials. The tables are rewritten after every episode, so an
interrupted run keeps everything it finished.
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Callable

from simbench.config import Suite
from simbench.records import AttemptRecord, EpisodeRecord, attempts_frame, episodes_frame, write_parquet
from simbench.report import render_report


@dataclass(frozen=True)
class RunConfig:
    detector: str
    suite: Suite
    tracks: tuple[str, ...]
    scenes: int
    trials: int
    seed: int = 0


def _git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for pkg in ("simbench", "mujoco", "mink", "numpy", "trimesh", "torch", "pandas"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def manifest(cfg: RunConfig, detector_info: dict[str, object]) -> dict[str, object]:
    return {
        "simbench": "run",
        "detector": cfg.detector,
        "detector_info": detector_info,
        "suite": cfg.suite.to_dict(),
        "tracks": list(cfg.tracks),
        "scenes": cfg.scenes,
        "trials": cfg.trials,
        "seed": cfg.seed,
        "versions": _versions(),
        "git_revision": _git_revision(),
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": __import__("os").cpu_count()},
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def write_tables(out: Path, attempts: list[AttemptRecord], episodes: list[EpisodeRecord], title: str) -> str:
    """(Re)write the parquet tables and the three report files; returns the markdown report."""
    att, eps = attempts_frame(attempts), episodes_frame(episodes)
    write_parquet(att, out / "attempts.parquet")
    write_parquet(eps, out / "episodes.parquet")
    md = render_report(att, eps, "md", title=title)
    (out / "report.md").write_text(md)
    (out / "table4.csv").write_text(render_report(att, eps, "csv", title=title))
    (out / "table4.tex").write_text(render_report(att, eps, "tex", title=title))
    return md


def run_benchmark(cfg: RunConfig, out: Path, progress: Callable[[str], None] = print) -> str:
    """Run every (track, scene, trial) episode and write the run directory; returns the report."""
    from simbench.detectors.registry import get_detector
    from simbench.episode import SceneRuntime, run_episode

    detector = get_detector(cfg.detector)
    out.mkdir(parents=True, exist_ok=True)
    info = {"name": getattr(detector, "name", cfg.detector),
            "needs_privileged": bool(getattr(detector, "needs_privileged", False)),
            "class": f"{type(detector).__module__}.{type(detector).__qualname__}"}
    (out / "manifest.json").write_text(json.dumps(manifest(cfg, info), indent=2, default=str))
    attempts: list[AttemptRecord] = []
    episodes: list[EpisodeRecord] = []
    total = len(cfg.tracks) * cfg.scenes * cfg.trials
    title = f"simbench {cfg.suite.name} — detector {info['name']}"
    t0 = time.perf_counter()
    for track in cfg.tracks:
        for scene in range(1, cfg.scenes + 1):
            rt = SceneRuntime.build(cfg.suite, track, scene)
            try:
                for trial in range(cfg.trials):
                    ep, att = run_episode(rt, detector, trial, cfg.seed)
                    episodes.append(ep)
                    attempts.extend(att)
                    write_tables(out, attempts, episodes, title)
                    n_att = sum(e.attempts for e in episodes)
                    n_ok = sum(e.successes for e in episodes)
                    rate = f"{n_ok / n_att:.1%}" if n_att else "-"
                    elapsed = time.perf_counter() - t0
                    eta = elapsed / len(episodes) * (total - len(episodes))
                    progress(f"[{len(episodes)}/{total}] {track} scene {scene} trial {trial}: "
                             f"{ep.successes}/{ep.attempts} ok, {ep.end_reason} | running success {rate} "
                             f"over {n_att} attempts | ETA {eta:.0f} s")
            finally:
                rt.close()
    return write_tables(out, attempts, episodes, title)
