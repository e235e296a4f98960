"""The Ray backend: W actors, each running a :class:`~simbench.runtime.worker.EpisodeWorker`.

One actor per worker slot (not a task per episode): the runner then knows which episode an
actor holds when it dies, and a slot keeps its scene runtime between episodes (scene
affinity), exactly as a local worker process does. Each episode is one method call (a Ray
task on that actor). Without an address a local Ray of W CPUs is started and stopped; with
one (``auto``, ``ray://host:10001``...) the run joins that cluster, where simbench and the
detector must be importable.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from simbench.runtime.backends.base import Event
from simbench.runtime.store import EpisodeKey
from simbench.runtime.worker import EpisodeResult, EpisodeWorker, WorkerSpec, thread_env

__all__ = ["RayPool"]

class _RayWorker:
    """Ray actor body: the same worker as a local process."""

    def __init__(self, spec: WorkerSpec, path: list[str]) -> None:
        for p in reversed(path):  # plug-in detectors importable from the driver's sys.path
            if p not in sys.path:
                sys.path.insert(0, p)
        self.worker = EpisodeWorker(spec)

    def ready(self) -> int:
        return os.getpid()

    def run(self, key: EpisodeKey) -> EpisodeResult:
        return self.worker.run(tuple(key))  # type: ignore[arg-type]


class RayPool:
    """W Ray actors; ``address`` None starts (and later stops) a local Ray of W CPUs."""

    def __init__(self, spec: WorkerSpec, workers: int, address: str | None = None) -> None:
        import ray

        self._ray, self.spec, self.workers = ray, spec, workers
        self._owns = not ray.is_initialized()
        t0 = time.perf_counter()
        if self._owns:
            env = thread_env()
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                      "runtime_env": {"env_vars": env}, "configure_logging": False}
            if address:
                ray.init(address=address, **kwargs)
            else:
                ray.init(num_cpus=workers, **kwargs)
        self.startup_s = time.perf_counter() - t0
        self.stop_s = 0.0  # ray.shutdown() of a Ray this pool started (timed in close)
        self._cls = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_RayWorker)
        self._actors: dict[int, Any] = {}
        self._refs: dict[Any, tuple[int, str]] = {}
        self._path = [p for p in sys.path if p and os.path.isdir(p)]

    def start(self) -> None:
        for slot in range(self.workers):
            self._spawn(slot)

    def _spawn(self, slot: int) -> None:
        actor = self._cls.remote(self.spec, self._path)
        self._actors[slot] = actor
        self._refs[actor.ready.remote()] = (slot, "ready")

    def submit(self, slot: int, key: EpisodeKey) -> None:
        self._refs[self._actors[slot].run.remote(key)] = (slot, "result")

    def poll(self, timeout: float) -> list[Event]:
        ray = self._ray
        if not self._refs:
            time.sleep(timeout)
            return []
        done, _ = ray.wait(list(self._refs), num_returns=1, timeout=timeout)
        if done:  # collect whatever else is ready too
            done, _ = ray.wait(list(self._refs), num_returns=len(self._refs), timeout=0)
        events: list[Event] = []
        for ref in done:
            slot, kind = self._refs.pop(ref)
            try:
                events.append((slot, kind, ray.get(ref)))
            except ray.exceptions.RayActorError as exc:
                creation = "creation task" in str(exc) and kind == "ready"
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                events.append((slot, "init_error" if creation else "died", f"Ray actor died: {first}"))
            except ray.exceptions.RayError as exc:
                events.append((slot, "died", f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"))
        return events

    def restart(self, slot: int) -> None:
        self.kill(slot)
        self._refs = {r: v for r, v in self._refs.items() if v[0] != slot}
        self._spawn(slot)

    def kill(self, slot: int) -> None:
        actor = self._actors.get(slot)
        if actor is not None:
            self._ray.kill(actor, no_restart=True)

    def close(self) -> None:
        for slot in list(self._actors):
            self.kill(slot)
        self._actors.clear()
        self._refs.clear()
        if self._owns:
            t0 = time.perf_counter()
            self._ray.shutdown()
            self.stop_s = time.perf_counter() - t0
