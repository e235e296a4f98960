"""The local backend: W ``spawn`` processes on this machine, talking over pipes.

``spawn`` rather than ``fork``: a child inherits no MuJoCo or GL state. A worker's death shows
on its process sentinel, and messages it sent before dying are still delivered.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection, wait
from typing import Any

from simbench.runtime.backends.base import Event
from simbench.runtime.store import EpisodeKey
from simbench.runtime.worker import WorkerSpec, thread_env, worker_main

__all__ = ["LocalPool"]


@contextmanager
def _environ(values: dict[str, str]) -> Iterator[None]:
    """Temporarily set environment variables (spawned children copy the environment)."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v



def _exit_message(code: int | None) -> str:
    if code is None:
        return "exit status unknown"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"



class LocalPool:
    """W ``spawn`` processes running :func:`simbench.runtime.worker.worker_main`."""

    def __init__(self, spec: WorkerSpec, workers: int) -> None:
        self.spec, self.workers, self.startup_s, self.stop_s = spec, workers, 0.0, 0.0
        self._ctx = mp.get_context("spawn")
        self._procs: dict[int, tuple[Any, Connection]] = {}

    def start(self) -> None:
        for slot in range(self.workers):
            self._spawn(slot)

    def _spawn(self, slot: int) -> None:
        here, there = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(target=worker_main, args=(there, self.spec, os.getpid()), name=f"simbench-worker-{slot}",
                                 daemon=True)
        with _environ(thread_env()):
            proc.start()
        there.close()
        self._procs[slot] = (proc, here)

    def submit(self, slot: int, key: EpisodeKey) -> None:
        try:
            self._procs[slot][1].send(key)
        except OSError:
            pass  # it died: its sentinel reports that on the next poll

    def poll(self, timeout: float) -> list[Event]:
        owner: dict[Any, int] = {}
        for slot, (proc, conn) in self._procs.items():
            owner[conn] = slot
            owner[proc.sentinel] = slot
        events: list[Event] = []
        dead: set[int] = set()
        for obj in wait(list(owner), timeout):
            slot = owner[obj]
            if slot in dead:
                continue
            proc, conn = self._procs[slot]
            try:
                while conn.poll():  # messages sent before a death are still delivered
                    kind, payload = conn.recv()
                    events.append((slot, kind, payload))
                    if kind == "init_error":
                        dead.add(slot)
            except (EOFError, OSError):
                pass
            if not proc.is_alive() and slot not in dead:
                proc.join(1.0)
                events.append((slot, "died", _exit_message(proc.exitcode)))
                dead.add(slot)
        return events

    def restart(self, slot: int) -> None:
        proc, conn = self._procs.pop(slot)
        conn.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5.0)
        self._spawn(slot)

    def kill(self, slot: int) -> None:
        proc, _ = self._procs[slot]
        if proc.is_alive():
            proc.kill()

    def close(self) -> None:
        for proc, conn in self._procs.values():
            try:
                conn.send(None)
            except OSError:
                pass
        deadline = time.monotonic() + 5.0
        for proc, conn in self._procs.values():
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)
            conn.close()
        self._procs.clear()
