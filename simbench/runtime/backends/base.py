"""What the scheduler needs from a worker pool, whatever runs the workers."""

from __future__ import annotations

from typing import Any, Protocol

from simbench.runtime.store import EpisodeKey

__all__ = ["Event", "Pool"]

Event = tuple[int, str, Any]
"""``(slot, kind, payload)``; kind is ``"ready"``, ``"result"``, ``"died"`` or ``"init_error"``."""


class Pool(Protocol):
    """W worker slots, each playing one episode at a time.

    ``poll`` returns the events since the last call; a slot's death is an event, not an
    exception, so the scheduler can requeue that slot's episode.
    """

    startup_s: float
    stop_s: float

    def start(self) -> None: ...
    def submit(self, slot: int, key: EpisodeKey) -> None: ...
    def poll(self, timeout: float) -> list[Event]: ...
    def restart(self, slot: int) -> None: ...
    def kill(self, slot: int) -> None: ...
    def close(self) -> None: ...
