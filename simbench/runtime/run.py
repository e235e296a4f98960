"""``simbench run``: every episode of a configuration, on W workers, into a run directory.

Run directory: ``manifest.json`` (configuration and its hash, seeds, versions,
git revision, machine, one entry per session), ``results.jsonl`` (the crash-safe store,
:mod:`simbench.runtime.store`), and derived from it ``attempts.parquet``,
``episodes.parquet``, ``report.md``, ``report.html``, ``table4.csv``, ``table4.tex``,
``thumbnails/`` (one JPEG per attempt, :mod:`simbench.harness.thumbnail`; not with
``--no-thumbnails``)
and ``videos/`` with ``--video``. The derived files are rewritten atomically (temp file + rename) at most once
a second while running and at the end; rows are sorted by (track, scene, trial, attempt)
so they do not depend on which worker finished first.

Rerunning into the same directory (or ``--resume``) plays only the episodes not yet in the
store; a directory holding another configuration is refused. The configuration hash covers
what determines results — suite, detector, tracks, scenes, trials, seed, detect timeout —
and not how they are computed (workers, backend, video, the directory).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from simbench.evaluation.report import PRIVILEGED_LABEL, SEALED_LABEL, render_report
from simbench.evaluation.tables import attempts_frame, episodes_frame, write_parquet
from simbench.files import atomic_path, atomic_write
from simbench.harness.thumbnail import thumbnail_path
from simbench.runtime.machine import machine_info
from simbench.runtime.probe import DetectorInfo, describe_detector, worker_detector
from simbench.runtime.progress import PlainProgress, Progress
from simbench.runtime.scheduler import RunCallbacks, RunStats, run_episodes
from simbench.runtime.store import (
    EpisodeKey,
    FailedEpisode,
    ResultsStore,
    StoredEpisode,
)
from simbench.runtime.worker import EpisodeResult, WorkerSpec
from simbench.world.suite import Suite, parse_suite

__all__ = [
    "ConfigMismatchError",
    "RunConfig",
    "RunOptions",
    "RunResult",
    "check_resumable",
    "config_from_manifest",
    "load_manifest",
    "run_benchmark",
    "sorted_tables",
    "write_tables",
]

MANIFEST = "manifest.json"
# The tables are rewritten while a run goes on (for whoever watches it; results.jsonl is what
# survives a crash), at most once a second and at most 5 % of one core: a rewrite of 7,500
# attempts takes ~0.5 s (parquet plus the md/csv/tex report), and on a 2-core machine a driver
# rewriting after every episode would take a sixth of the machine from the workers.
REWRITE_EVERY_S = 1.0
REWRITE_CPU_SHARE = 0.05


class ConfigMismatchError(ValueError):
    """The run directory holds results of another configuration (one-line message)."""


@dataclass(frozen=True)
class RunConfig:
    """What determines the results (hashed)."""

    detector: str
    suite: Suite
    tracks: tuple[str, ...]
    scenes: int
    trials: int
    seed: int = 0
    detect_timeout: float | None = 30.0  # seconds; None = no limit
    suite_toml: str = ""  # the suite file's text, kept in the manifest so --resume can rebuild it
    detector_weights: str = ""  # digest of the detector's weights file (weights_digest); "" = none
    detector_config: str = ""  # the detector's resolved Config as canonical JSON; "" = it has none

    def episode_keys(self) -> list[EpisodeKey]:
        return [(t, s, k) for t in self.tracks for s in range(1, self.scenes + 1) for k in range(self.trials)]

    def hashed(self) -> dict[str, Any]:
        suite = self.suite.to_dict()
        suite.pop("source", None)  # the same suite loaded from another path is the same suite
        out = {"suite": suite, "detector": self.detector, "tracks": list(self.tracks), "scenes": self.scenes,
               "trials": self.trials, "seed": self.seed, "detect_timeout": self.detect_timeout}
        if self.detector_weights:  # only learned detectors: older weightless runs keep their hash
            out["detector_weights"] = self.detector_weights
        if self.detector_config:  # a changed default of a detector option changes the hash
            out["detector_config"] = json.loads(self.detector_config)
        return out

    def config_hash(self) -> str:
        text = json.dumps(self.hashed(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunOptions:
    """How the results are computed (not hashed)."""

    workers: int = 1
    backend: str = "local"
    ray_address: str | None = None
    video: bool = False
    video_failures_only: bool = False  # with video: keep only episodes with a failed attempt
    thumbnails: bool = True  # thumbnails/<track>-sNN-tNN-aNN.jpg per attempt (a few kB each)
    retries: int = 1  # a worker death retries its episode this many times
    sealed: bool = False  # run the detector behind the protocol in its own process
    episode_timeout: float | None = None  # s; None = a generous default from the suite


@dataclass
class RunResult:
    report: str
    out: Path
    total: int
    finished: int
    failures: list[FailedEpisode]
    stats: RunStats
    health: str  # one line: fault counts

    def __str__(self) -> str:
        return self.report


def _git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for pkg in ("simbench", "mujoco", "mink", "numpy", "trimesh", "torch", "pandas", "ray"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _asset_digests(cfg: RunConfig) -> dict[str, str]:
    """SHA-256 (16 hex) of what the results rest on: the robot model, the suite text, the weights."""
    from simbench.world import robot

    def digest(data: bytes) -> str:
        return hashlib.sha256(data).hexdigest()[:16]

    return {"robot_xml": digest(Path(robot.ROBOT_XML).read_bytes()) if Path(robot.ROBOT_XML).is_file() else "",
            "suite": digest(cfg.suite_toml.encode()), "weights": cfg.detector_weights}


def _write_atomic(path: Path, data: bytes | str) -> None:
    atomic_write(path, data, fsync=True)


def load_manifest(out: Path) -> dict[str, Any] | None:
    path = Path(out) / MANIFEST
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def config_from_manifest(m: dict[str, Any]) -> RunConfig:
    """The configuration a run directory was made with (for ``--resume`` without flags)."""
    c = m.get("config") or {}
    if not c.get("suite_toml"):
        raise ConfigMismatchError("the manifest lacks the configuration needed to resume (an older run?)")
    import tomllib

    suite = parse_suite(tomllib.loads(c["suite_toml"]), source=str(m.get("suite", {}).get("source", "")))
    return RunConfig(detector=c["detector"], suite=suite, tracks=tuple(c["tracks"]), scenes=int(c["scenes"]),
                     trials=int(c["trials"]), seed=int(c["seed"]), detect_timeout=c.get("detect_timeout"),
                     suite_toml=c["suite_toml"])


def check_resumable(cfg: RunConfig, out: Path) -> bool:
    """True when ``out`` holds a run of this configuration; raises on another configuration."""
    m = load_manifest(out)
    if m is None:
        if (Path(out) / "results.jsonl").exists():
            raise ConfigMismatchError(f"{out} has results but no readable {MANIFEST}; use another --out")
        return False
    theirs = m.get("config_hash")
    if theirs == cfg.config_hash():
        return True
    old = m.get("config", {}).get("hashed", {})
    new = cfg.hashed()
    diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k)) or ["(unknown)"]
    raise ConfigMismatchError(f"refusing to resume {out}: it holds configuration {theirs}, this is "
                              f"{cfg.config_hash()} (differs in: {', '.join(diff)}); use another --out")


def _manifest(cfg: RunConfig, info: dict[str, Any], suite_source: str) -> dict[str, Any]:
    return {
        "simbench": "run",
        "config_hash": cfg.config_hash(),
        "config": {"detector": cfg.detector, "tracks": list(cfg.tracks), "scenes": cfg.scenes,
                   "trials": cfg.trials, "seed": cfg.seed, "detect_timeout": cfg.detect_timeout,
                   "suite_toml": cfg.suite_toml, "hashed": cfg.hashed()},
        "detector": cfg.detector,
        "detector_info": info,
        "suite": {**cfg.suite.to_dict(), "source": suite_source},
        "tracks": list(cfg.tracks), "scenes": cfg.scenes, "trials": cfg.trials, "seed": cfg.seed,
        "episodes_total": len(cfg.episode_keys()),
        "versions": _versions(),
        "assets": _asset_digests(cfg),
        "git_revision": _git_revision(),
        "machine": machine_info(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "sessions": [],
    }


def sorted_tables(store: ResultsStore, tracks: tuple[str, ...]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Attempts and episodes frames of the store, rows in (track, scene, trial, attempt) order."""
    order = {t: i for i, t in enumerate(tracks)}
    stored = sorted(store.episodes.values(), key=lambda s: (order.get(s.key[0], len(order)), s.key[0], *s.key[1:]))
    attempts, errors = [], []
    for s in stored:
        for a in sorted(s.attempts, key=lambda a: a.attempt):
            attempts.append(a)
            errors.append(s.errors.get(a.attempt, ""))
    att = attempts_frame(attempts)
    att["error"] = pd.Series(errors, dtype=object)  # why a detector_error happened (extra column)
    return att, episodes_frame([s.episode for s in stored])


def write_tables(out: Path, store: ResultsStore, tracks: tuple[str, ...], title: str, health: str = "",
                 html: bool = False) -> str:
    """(Re)write the parquet tables and the report files atomically; returns the markdown report.

    ``html``: also ``report.html`` with its figures (a second or two of matplotlib, so only
    for the finished run, not for the rewrites while it goes on)."""
    att, eps = sorted_tables(store, tracks)
    for df, name in ((att, "attempts.parquet"), (eps, "episodes.parquet")):
        with atomic_path(out / name) as tmp:
            write_parquet(df, tmp)
    md = render_report(att, eps, "md", title=title)
    if health:
        md = f"{md.rstrip()}\n\nRun health: {health}\n"
    _write_atomic(out / "report.md", md)
    _write_atomic(out / "table4.csv", render_report(att, eps, "csv", title=title))
    _write_atomic(out / "table4.tex", render_report(att, eps, "tex", title=title))
    if html:
        from simbench.evaluation.html_report import render_html_report
        try:
            page = render_html_report({out.name: (att, eps)}, title, run_dirs={out.name: out})
        except Exception as exc:  # noqa: BLE001 - the page is a by-product; the tables above stand
            print(f"simbench: report.html not written: {type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            _write_atomic(out / "report.html", page)
    return md


def health_line(store: ResultsStore, stats: RunStats | None = None) -> str:
    """Fault counts of the run: detector errors by kind, sim errors, worker deaths, failures."""
    outcomes: Counter[str] = Counter()
    kinds: Counter[str] = Counter()
    sim_episodes = 0
    for s in store.episodes.values():
        outcomes.update(a.outcome for a in s.attempts)
        kinds.update(s.info.get("error_kinds", {}).values())
        sim_episodes += int(s.episode.end_reason == "sim_error")
    by_kind = ", ".join(f"{k} {kinds[k]}" for k in ("raised", "invalid", "timeout") if kinds[k])
    parts = [f"detector_error attempts {outcomes['detector_error']}" + (f" ({by_kind})" if by_kind else ""),
             f"sim_error episodes {sim_episodes}"]
    if stats is not None:
        parts.append(f"worker deaths {stats.worker_deaths} (episodes retried {stats.retried})")
    parts.append(f"failed episodes {len(store.failures)}")
    return "; ".join(parts)


def _default_episode_timeout(cfg: RunConfig) -> float:
    """Generous wall limit of one episode: a GIL-holding hang is the only thing it catches."""
    most = max(max(list(t.objects) + [t.extra_objects[1]]) for t in cfg.suite.tracks.values())
    attempts = max(1.0, cfg.suite.protocol.max_attempts_factor * most)
    return 1800.0 + attempts * 2.0 * (cfg.detect_timeout or 30.0)


def run_benchmark(cfg: RunConfig, out: Path, progress: Progress | Callable[[str], None] | None = None,
                  options: RunOptions | None = None, detector: DetectorInfo | None = None) -> RunResult:
    """Play every episode not yet in ``out``'s store, then write the tables and the report.

    ``detector``: the :func:`describe_detector` of ``cfg.detector`` when the caller already
    built it (the CLI does, to fail before writing anything); built here otherwise.
    """
    opts = options or RunOptions()
    display = progress if isinstance(progress, Progress) else PlainProgress(progress)
    described = detector or describe_detector(cfg.detector, opts.sealed)  # fails here, before any worker
    cfg = described.apply(cfg)
    resuming = check_resumable(cfg, out)
    info = described.manifest()
    out.mkdir(parents=True, exist_ok=True)
    store = ResultsStore(out).open(cfg.config_hash())
    try:
        manifest = load_manifest(out) if resuming else None
        manifest = manifest or _manifest(cfg, info, cfg.suite.source)
        session: dict[str, Any] = {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "workers": opts.workers,
                                   "backend": opts.backend, "sealed": described.sealed,
                                   "restored": len(store.episodes),
                                   "dropped_records": store.dropped}
        manifest["sessions"].append(session)
        _write_atomic(out / MANIFEST, json.dumps(manifest, indent=2, default=str))
        title = f"simbench {cfg.suite.name} — detector {info['name']}" + (
            PRIVILEGED_LABEL if info["needs_privileged"] else "") + (SEALED_LABEL if described.sealed else "")
        keys = [k for k in cfg.episode_keys() if k not in store.episodes]
        display.start(len(cfg.episode_keys()), [(s.episode, s.attempts) for s in store.episodes.values()])
        next_write = [0.0]

        def rewrite() -> None:
            if time.monotonic() >= next_write[0]:
                t0 = time.monotonic()
                write_tables(out, store, cfg.tracks, title)
                took = time.monotonic() - t0
                next_write[0] = t0 + took + max(REWRITE_EVERY_S, took / REWRITE_CPU_SHARE)

        def on_result(r: EpisodeResult, tries: int) -> None:
            assert r.episode is not None
            store.add_episode(StoredEpisode(key=r.key, episode=r.episode, attempts=r.attempts, errors=r.errors,
                                            info={"pid": r.pid, "tries": tries, "error_kinds": r.error_kinds}))
            for attempt, jpeg in r.thumbnails:  # by-products: no fsync (a crash may lose a few)
                path = thumbnail_path(out, r.key, attempt)
                path.parent.mkdir(exist_ok=True)
                atomic_write(path, jpeg)
            display.episode(r.episode, r.attempts)
            rewrite()

        def on_failed(key: EpisodeKey, reason: str, tries: int) -> None:
            store.add_failure(FailedEpisode(key=key, error=reason, tries=tries))
            display.failed(f"{key[0]} scene {key[1]} trial {key[2]}", reason)

        spec = WorkerSpec(suite=cfg.suite, detector=worker_detector(cfg.detector, opts.sealed), seed=cfg.seed, detect_timeout=cfg.detect_timeout,
                          video_dir=str(out / "videos") if opts.video else None,
                          video_failures_only=opts.video_failures_only, thumbnails=opts.thumbnails)
        callbacks = RunCallbacks(on_result=on_result, on_failed=on_failed, on_note=display.note,
                                 on_tick=display.tick)
        try:
            stats = run_episodes(spec, keys, callbacks, workers=opts.workers, backend=opts.backend,
                                 ray_address=opts.ray_address, retries=opts.retries,
                                 episode_timeout=opts.episode_timeout or _default_episode_timeout(cfg))
        finally:
            display.close()
        health = health_line(store, stats)
        report = write_tables(out, store, cfg.tracks, title, health, html=True)
        session.update({"finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "played": stats.wall_s,
                        "episodes_played": len(keys) - stats.failed, "health": health,
                        "backend_startup_s": stats.startup_s, "scene_builds": stats.scene_builds})
        manifest["status"] = {"episodes_total": len(cfg.episode_keys()), "episodes_done": len(store.episodes),
                              "episodes_failed": sorted(map(list, store.failures)), "health": health}
        _write_atomic(out / MANIFEST, json.dumps(manifest, indent=2, default=str))
        return RunResult(report=report, out=out, total=len(cfg.episode_keys()), finished=len(store.episodes),
                         failures=list(store.failures.values()), stats=stats, health=health)
    finally:
        store.close()
