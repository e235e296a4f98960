"""Episode scheduling over worker processes: a local spawn pool or Ray, with retries.

The runner hands episode keys ``(track, scene, trial)`` to W workers, one at a time each,
so it always knows which episode a worker is playing:

- scene affinity: a free worker gets the next trial of the scene it last played; when that
  scene has none left it takes the scene with the fewest busy workers and most trials left.
  A worker therefore builds each scene's model once (``simbench.runtime.worker``);
- ``local``: W processes started with ``spawn`` (no inherited MuJoCo/GL state), talking
  over pipes; a worker's death shows on its process sentinel;
- ``ray``: W Ray actors running the same :class:`~simbench.runtime.worker.EpisodeWorker`, each
  episode a task on an actor; a local Ray (``ray.init(num_cpus=W)``) without an address, a
  cluster with one (simbench and the detector must be importable there);
- a worker that dies (or outlives ``episode_timeout``, then it is killed) is reported, its
  episode goes back to the front of the queue once, and fails for good the second time;
- results arrive through callbacks in completion order; the caller makes them durable.

Results are independent of the backend, W and the schedule (see ``simbench.runtime.worker``).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from simbench.runtime.backends.base import Pool
from simbench.runtime.backends.local import LocalPool
from simbench.runtime.store import EpisodeKey
from simbench.runtime.worker import (
    EpisodeResult,
    WorkerSpec,
)

__all__ = ["BACKENDS", "RunCallbacks", "RunError", "RunStats", "Scheduler", "ray_available", "run_episodes"]

BACKENDS = ("local", "ray")
SceneId = tuple[str, int]


class RunError(RuntimeError):
    """The run cannot go on (no worker can start); the message is one line."""


@dataclass
class RunCallbacks:
    on_result: Callable[[EpisodeResult, int], None]  # (result, tries)
    on_failed: Callable[[EpisodeKey, str, int], None]  # (key, reason, tries)
    on_note: Callable[[str, str], None] = lambda _kind, _msg: None  # ("death" | "error", message)
    on_tick: Callable[[int], None] = lambda _busy: None  # about twice a second: busy workers


@dataclass
class RunStats:
    startup_s: float = 0.0  # backend start (Ray's ray.init); worker imports are in the episodes
    stop_s: float = 0.0  # backend stop (Ray's ray.shutdown), the counterpart of startup_s
    workers_up_s: float = 0.0  # from the backend's start to every worker ready (imports, detector built)
    wall_s: float = 0.0
    worker_deaths: int = 0
    retried: int = 0
    failed: int = 0
    scene_builds: int = 0
    pids: set[int] = field(default_factory=set)
    cpu_s: float = 0.0  # CPU time the workers spent in episodes (all processes, all threads)


class Scheduler:
    """Pending episodes grouped by scene, handed out with scene affinity."""

    def __init__(self, keys: Iterable[EpisodeKey]) -> None:
        self._pending: dict[SceneId, list[int]] = {}
        for track, scene, trial in keys:
            self._pending.setdefault((track, scene), []).append(trial)
        self._order = {s: i for i, s in enumerate(self._pending)}
        for trials in self._pending.values():
            trials.sort()

    def __len__(self) -> int:
        return sum(len(t) for t in self._pending.values())

    def take(self, prefer: SceneId | None, busy: Counter[SceneId]) -> EpisodeKey | None:
        if prefer is None or not self._pending.get(prefer):
            open_scenes = [s for s, t in self._pending.items() if t]
            if not open_scenes:
                return None
            prefer = min(open_scenes, key=lambda s: (busy[s], -len(self._pending[s]), self._order[s]))
        trial = self._pending[prefer].pop(0)
        return (prefer[0], prefer[1], trial)

    def put_back(self, key: EpisodeKey) -> None:
        """A retried episode goes first in its scene."""
        self._pending.setdefault((key[0], key[1]), []).insert(0, key[2])
        self._order.setdefault((key[0], key[1]), len(self._order))


@dataclass
class _Slot:
    ready: bool = False
    key: EpisodeKey | None = None
    scene: SceneId | None = None
    started: float = 0.0
    watchdog: bool = False


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _make_pool(spec: WorkerSpec, backend: str, workers: int, ray_address: str | None) -> Pool:
    if backend == "local":
        return LocalPool(spec, workers)
    if backend == "ray":
        if not ray_available():
            raise RunError("the ray backend needs Ray: pip install 'simbench[ray]'")
        from simbench.runtime.backends.ray import RayPool

        return RayPool(spec, workers, ray_address)
    raise RunError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")


def run_episodes(spec: WorkerSpec, keys: list[EpisodeKey], callbacks: RunCallbacks, *, workers: int = 1,
                 backend: str = "local", ray_address: str | None = None, retries: int = 1,
                 episode_timeout: float | None = None) -> RunStats:
    """Play ``keys`` on ``workers`` workers; results and failures go to ``callbacks``."""
    t_start = time.perf_counter()
    stats = RunStats()
    if not keys:
        return stats
    workers = max(1, min(workers, len(keys)))
    pool = _make_pool(spec, backend, workers, ray_address)
    stats.startup_s = pool.startup_s
    sched, tries = Scheduler(keys), Counter[EpisodeKey]()
    slots = [_Slot() for _ in range(workers)]
    idle_deaths = 0
    t_pool = time.perf_counter()
    try:
        pool.start()
        while len(sched) or any(s.key for s in slots):
            busy = Counter(s.scene for s in slots if s.key and s.scene)
            for i, s in enumerate(slots):
                if s.ready and s.key is None:
                    key = sched.take(s.scene, busy)
                    if key is None:
                        break
                    s.key, s.scene, s.started, s.watchdog = key, (key[0], key[1]), time.monotonic(), False
                    busy[s.scene] += 1
                    pool.submit(i, key)
            for i, kind, payload in pool.poll(0.5):
                s = slots[i]
                if kind == "ready":
                    s.ready = True
                    if not stats.workers_up_s and all(x.ready for x in slots):
                        stats.workers_up_s = time.perf_counter() - t_pool
                elif kind == "init_error":
                    raise RunError(f"a worker could not start: {payload}")
                elif kind == "result" and s.key is not None:
                    key, s.key = s.key, None
                    tries[key] += 1
                    stats.pids.add(payload.pid)
                    stats.cpu_s += payload.cpu_s
                    stats.scene_builds += int(payload.built_scene)
                    if payload.error:
                        stats.failed += 1
                        callbacks.on_note("error", f"episode {_label(key)} failed: {payload.error}")
                        callbacks.on_failed(key, payload.error, tries[key])
                    else:
                        callbacks.on_result(payload, tries[key])
                elif kind == "died":
                    stats.worker_deaths += 1
                    why = f"killed by the watchdog after {episode_timeout:g} s" if s.watchdog else payload
                    key, s.key, s.scene, s.ready = s.key, None, None, False
                    if key is None:
                        idle_deaths += 1
                        callbacks.on_note("death", f"worker {i} died while idle ({why}); restarting it")
                        if idle_deaths > 2 * workers + 2:
                            raise RunError(f"workers keep dying before playing an episode ({why})")
                    else:
                        tries[key] += 1
                        if tries[key] <= retries:
                            stats.retried += 1
                            sched.put_back(key)
                            callbacks.on_note("death", f"worker {i} died playing {_label(key)} ({why}); retrying it")
                        else:
                            stats.failed += 1
                            reason = f"worker died {tries[key]} times ({why})"
                            callbacks.on_note("death", f"worker {i} died playing {_label(key)} ({why}); giving up on it")
                            callbacks.on_failed(key, reason, tries[key])
                    pool.restart(i)
            if episode_timeout is not None:
                now = time.monotonic()
                for i, s in enumerate(slots):
                    if s.key and not s.watchdog and now - s.started > episode_timeout:
                        s.watchdog = True
                        pool.kill(i)
            callbacks.on_tick(sum(1 for s in slots if s.key))
    finally:
        pool.close()
    stats.stop_s = pool.stop_s
    stats.wall_s = time.perf_counter() - t_start
    return stats


def _label(key: EpisodeKey) -> str:
    return f"{key[0]} scene {key[1]} trial {key[2]}"
