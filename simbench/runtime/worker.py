"""The worker side of a run: play episodes by key, in whatever process the runner chose.

An :class:`EpisodeWorker` holds one detector instance and a small cache of
:class:`~simbench.harness.episode.SceneRuntime` objects, so a worker builds each scene's model once
and reuses it for the scene's trials (the runner hands a worker trials of the same scene).
An episode is a pure function of its key: ``run_episode`` resets physics from the trial's
seeds (CRC32-based, identical in every process) and the detector is ``reset`` with the
trial's seed, so which worker ran what before does not change a result (tested: a reused
runtime gives the same records as a fresh one).

Faults become data, never a dead run:

- the detector raising, returning invalid grasps (NaN...) or running past the detect
  timeout: a ``detector_error`` attempt (episode loop), with its reason in ``errors``;
- physics divergence (a MuJoCo bad-qpos/qvel/qacc warning or a non-finite state, also
  during the layout's settling): a ``sim_error`` episode;
- any other exception: :attr:`EpisodeResult.error` set; the runner records a failed episode.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from simbench.api.records import AttemptRecord, EpisodeRecord
from simbench.runtime.store import EpisodeKey
from simbench.world.suite import Suite

__all__ = ["EpisodeResult", "EpisodeWorker", "WorkerSpec", "thread_env", "worker_main"]

CACHE_SIZE = 2  # runtimes kept per worker: the current scene and one being retried


@dataclass(frozen=True)
class WorkerSpec:
    """What every worker needs to play episodes (picklable)."""

    suite: Suite
    detector: str
    seed: int
    detect_timeout: float | None = None
    video_dir: str | None = None
    video_failures_only: bool = False  # keep only videos of episodes with a failed attempt
    thumbnails: bool = False  # return each attempt's thumbnail JPEG (simbench.harness.thumbnail)


@dataclass(frozen=True)
class EpisodeResult:
    key: EpisodeKey
    episode: EpisodeRecord | None
    attempts: tuple[AttemptRecord, ...] = ()
    errors: dict[int, str] = field(default_factory=dict)  # attempt -> detector error reason
    error_kinds: dict[int, str] = field(default_factory=dict)  # attempt -> raised/invalid/timeout
    error: str = ""  # the episode could not be played (a harness exception)
    thumbnails: tuple[tuple[int, bytes], ...] = ()  # (attempt, JPEG), for the driver to store
    pid: int = 0
    built_scene: bool = False  # this episode had to build its scene's runtime
    cpu_s: float = 0.0  # CPU time of the worker process spent on this episode (all its threads)


def thread_env() -> dict[str, str]:
    """Environment for worker processes: one BLAS/OpenMP thread each.

    W single-threaded workers use W cores without oversubscription, and numerical kernels
    never depend on a thread count, which keeps results identical for any ``--workers``.
    Values the user set are kept.
    """
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
    env = {n: os.environ.get(n, "1") for n in names}
    env["MUJOCO_GL"] = os.environ.get("MUJOCO_GL", "egl")
    return env


class EpisodeWorker:
    """One detector and a cache of scene runtimes; :meth:`run` plays an episode by key."""

    def __init__(self, spec: WorkerSpec) -> None:
        from simbench.api.registry import get_detector

        self.spec = spec
        self.detector = get_detector(spec.detector)
        self._runtimes: OrderedDict[tuple[str, int], Any] = OrderedDict()
        self.builds = 0

    def _runtime(self, track: str, scene: int) -> tuple[Any, bool]:
        from simbench.harness.episode import SceneRuntime

        key = (track, scene)
        if key in self._runtimes:
            self._runtimes.move_to_end(key)
            return self._runtimes[key], False
        while len(self._runtimes) >= CACHE_SIZE:
            _, old = self._runtimes.popitem(last=False)
            old.close()
        rt = SceneRuntime.build(self.spec.suite, track, scene)
        self._runtimes[key] = rt
        self.builds += 1
        return rt, True

    def _evict(self, track: str, scene: int) -> None:
        rt = self._runtimes.pop((track, scene), None)
        if rt is not None:
            rt.close()

    def run(self, key: EpisodeKey) -> EpisodeResult:
        cpu0 = time.process_time()
        result = self._run(key)
        return replace(result, cpu_s=time.process_time() - cpu0)

    def _run(self, key: EpisodeKey) -> EpisodeResult:
        from simbench.control.divergence import divergence
        from simbench.control.executor import SimulationError
        from simbench.harness.detector_call import recording
        from simbench.harness.episode import run_episode

        track, scene, trial = key
        pid = os.getpid()
        try:
            rt, built = self._runtime(track, scene)
        except Exception as exc:  # noqa: BLE001 - a scene that cannot be built fails its episode only
            return EpisodeResult(key, None, error=f"scene build failed: {type(exc).__name__}: {exc}", pid=pid)
        video = self._video(rt, key)
        thumbs: list[tuple[int, bytes]] | None = [] if self.spec.thumbnails else None
        try:
            with recording(video.on_detect if video else None) as calls:
                try:
                    episode, attempts = run_episode(rt, self.detector, trial, self.spec.seed,
                                                    detect_timeout=self.spec.detect_timeout, thumbnails=thumbs)
                except SimulationError:  # diverged outside an attempt (the executor catches its own)
                    episode, attempts = self._sim_error_episode(rt, key), []
        except Exception as exc:  # noqa: BLE001 - a harness bug fails this episode, not the run
            self._evict(track, scene)  # its state is suspect
            if video:
                self._finish_video(video, key, None, [])
            return EpisodeResult(key, None, error=f"{type(exc).__name__}: {exc}", pid=pid, built_scene=built)
        why = divergence(rt.data)
        if why and episode.end_reason != "sim_error":
            episode = replace(episode, end_reason="sim_error", cleared=False)
        errors, kinds = {}, {}
        for a in attempts:
            if a.outcome == "detector_error" and 0 < a.attempt <= len(calls):
                errors[a.attempt] = calls[a.attempt - 1].error  # one detect call per attempt
                kinds[a.attempt] = calls[a.attempt - 1].kind
        if video:
            if self.spec.video_failures_only and attempts and all(a.success for a in attempts):
                video.discard()
            else:
                self._finish_video(video, key, episode, attempts)
        return EpisodeResult(key, episode, tuple(attempts), errors, kinds, pid=pid, built_scene=built,
                             thumbnails=tuple(thumbs or ()))

    def _sim_error_episode(self, rt: Any, key: EpisodeKey) -> EpisodeRecord:
        track, scene, trial = key
        return EpisodeRecord(track=track, scene=scene, trial=trial, seed=self.spec.seed,
                             n_objects=len(rt.scene.info.objects), attempts=0, successes=0, cleared=False,
                             lost=0, end_reason="sim_error", placed=0)

    def _video(self, rt: Any, key: EpisodeKey) -> Any:
        if not self.spec.video_dir:
            return None
        from simbench.harness.video import EpisodeVideo, video_path

        video = EpisodeVideo(rt, video_path(Path(self.spec.video_dir), *key))
        video.attach()
        return video

    @staticmethod
    def _finish_video(video: Any, key: EpisodeKey, episode: EpisodeRecord | None,
                      attempts: list[AttemptRecord]) -> None:
        try:
            video.finish(episode, attempts)
        except Exception as exc:  # noqa: BLE001 - a video is a by-product; the episode's result stands
            print(f"simbench: no video of {key}: {type(exc).__name__}: {exc}", file=sys.stderr)

    def close(self) -> None:
        for rt in self._runtimes.values():
            rt.close()
        self._runtimes.clear()
        close = getattr(self.detector, "close", None)  # a served detector: stop its process
        if callable(close):
            close()


def _die_with_parent() -> None:
    """Linux: SIGKILL this process when the runner dies, so a killed run leaves no orphans."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def worker_main(conn: Connection, spec: WorkerSpec, runner_pid: int) -> None:
    """Process entry point of the local pool: ``ready``, then one ``result`` per key received."""
    _die_with_parent()
    if os.getppid() != runner_pid:  # the runner died before the death signal was armed
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the runner's to handle (it stops us)
    try:
        worker = EpisodeWorker(spec)
    except BaseException as exc:  # noqa: BLE001 - reported to the runner, which stops the run
        conn.send(("init_error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", os.getpid()))
    try:
        while True:
            try:
                key = conn.recv()
            except (EOFError, OSError):
                return
            if key is None:
                return
            conn.send(("result", worker.run(tuple(key))))
    finally:
        worker.close()
