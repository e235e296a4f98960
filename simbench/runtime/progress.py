"""Run progress: episodes done of the total, attempts, the running success rate, ETA, faults.

:class:`ProgressState` holds the counts; a display renders them. On a terminal the display
is a live ``rich`` panel (bar, counts, ETA, busy workers, fault counts); otherwise, or when
the caller gives a line sink, plain lines: one per finished episode and one per fault event.
The ETA divides the episodes still to play by the rate of this session (episodes restored
by a resume do not count as fast ones).
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO, Any

from simbench.api.records import AttemptRecord, EpisodeRecord

__all__ = ["LiveProgress", "PlainProgress", "Progress", "ProgressState", "make_progress"]


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = round(seconds)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else (f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")


@dataclass
class ProgressState:
    total: int = 0
    restored: int = 0  # finished before this session (resume)
    done: int = 0  # finished in this session (includes failed)
    attempts: int = 0
    successes: int = 0
    failed: int = 0
    worker_deaths: int = 0
    busy: int = 0
    outcomes: Counter[str] = field(default_factory=Counter)
    sim_error_episodes: int = 0
    started: float = field(default_factory=time.monotonic)

    def add(self, episode: EpisodeRecord, attempts: list[AttemptRecord] | tuple[AttemptRecord, ...]) -> None:
        self.done += 1
        self.attempts += episode.attempts
        self.successes += episode.successes
        self.outcomes.update(a.outcome for a in attempts)
        self.sim_error_episodes += int(episode.end_reason == "sim_error")

    def restore(self, episode: EpisodeRecord, attempts: tuple[AttemptRecord, ...]) -> None:
        self.add(episode, attempts)
        self.done -= 1
        self.restored += 1

    @property
    def finished(self) -> int:
        return self.restored + self.done

    @property
    def rate(self) -> str:
        return f"{self.successes / self.attempts:.1%}" if self.attempts else "-"

    @property
    def eta_s(self) -> float:
        if not self.done:
            return float("nan")
        return (time.monotonic() - self.started) / self.done * (self.total - self.finished)

    def faults(self) -> str:
        parts = [f"{k} {self.outcomes[k]}" for k in ("detector_error", "sim_error") if self.outcomes[k]]
        if self.sim_error_episodes:
            parts.append(f"sim_error episodes {self.sim_error_episodes}")
        if self.worker_deaths:
            parts.append(f"worker deaths {self.worker_deaths}")
        if self.failed:
            parts.append(f"failed episodes {self.failed}")
        return ", ".join(parts)


class Progress:
    """Display interface; the base class shows nothing."""

    def __init__(self) -> None:
        self.state = ProgressState()

    def start(self, total: int, restored: list[tuple[EpisodeRecord, tuple[AttemptRecord, ...]]]) -> None:
        self.state = ProgressState(total=total)
        for ep, att in restored:
            self.state.restore(ep, att)

    def episode(self, episode: EpisodeRecord, attempts: tuple[AttemptRecord, ...]) -> None:
        self.state.add(episode, attempts)

    def failed(self, label: str, reason: str) -> None:
        self.state.done += 1
        self.state.failed += 1

    def note(self, kind: str, message: str) -> None:
        """An event: ``kind`` "death" (a worker died) or "error"."""
        self.state.worker_deaths += int(kind == "death")

    def tick(self, busy: int) -> None:
        self.state.busy = busy

    def close(self) -> None:
        pass


class PlainProgress(Progress):
    """One line per finished episode and per event, to a line sink (default: stderr)."""

    def __init__(self, sink: Callable[[str], None] | None = None) -> None:
        super().__init__()
        self._sink = sink or (lambda line: print(line, file=sys.stderr, flush=True))

    def start(self, total: int, restored: list[tuple[EpisodeRecord, tuple[AttemptRecord, ...]]]) -> None:
        super().start(total, restored)
        if restored:
            self._sink(f"resuming: {len(restored)} of {total} episodes already done")

    def episode(self, episode: EpisodeRecord, attempts: tuple[AttemptRecord, ...]) -> None:
        super().episode(episode, attempts)
        s = self.state
        faults = s.faults()
        self._sink(f"[{s.finished}/{s.total}] {episode.track} scene {episode.scene} trial {episode.trial}: "
                   f"{episode.successes}/{episode.attempts} ok, {episode.end_reason} | attempts {s.attempts}, "
                   f"success {s.rate} | ETA {_duration(s.eta_s)}" + (f" | {faults}" if faults else ""))

    def failed(self, label: str, reason: str) -> None:
        super().failed(label, reason)
        self._sink(f"[{self.state.finished}/{self.state.total}] {label}: FAILED ({reason})")

    def note(self, kind: str, message: str) -> None:
        super().note(kind, message)
        self._sink(f"warning: {message}")


class LiveProgress(Progress):
    """A live rich panel on a terminal; event lines print above it."""

    def __init__(self, stream: IO[str]) -> None:
        super().__init__()
        from rich.console import Console
        from rich.live import Live

        self._console = Console(file=stream)
        self._live = Live(console=self._console, refresh_per_second=4, transient=False,
                          get_renderable=self._render)

    def _render(self) -> Any:
        from rich.progress_bar import ProgressBar
        from rich.table import Table

        s = self.state
        grid = Table.grid(padding=(0, 1))
        grid.add_row(ProgressBar(total=max(1, s.total), completed=s.finished, width=30),
                     f"[bold]{s.finished}/{s.total}[/] episodes", f"attempts {s.attempts}",
                     f"success [bold]{s.rate}[/]", f"ETA {_duration(s.eta_s)}", f"workers busy {s.busy}")
        faults = s.faults()
        if faults:
            grid.add_row("", f"[yellow]{faults}[/]")
        return grid

    def start(self, total: int, restored: list[tuple[EpisodeRecord, tuple[AttemptRecord, ...]]]) -> None:
        super().start(total, restored)
        self._live.start()
        if restored:
            self._console.print(f"resuming: {len(restored)} of {total} episodes already done")

    def failed(self, label: str, reason: str) -> None:
        super().failed(label, reason)
        self._console.print(f"[red]{label}: FAILED[/] ({reason})")

    def note(self, kind: str, message: str) -> None:
        super().note(kind, message)
        self._console.print(f"[yellow]warning:[/] {message}")

    def close(self) -> None:
        self._live.stop()


def make_progress(stream: IO[str] | None = None) -> Progress:
    """Live panel when ``stream`` (default stderr) is a terminal, else plain lines to it."""
    stream = stream or sys.stderr
    if stream.isatty():
        return LiveProgress(stream)
    return PlainProgress(lambda line: print(line, file=stream, flush=True))
