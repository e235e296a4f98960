"""Crash-safe results store: ``results.jsonl``, one durable line per finished episode.

The store is the run's source of truth; the parquet tables and reports are derived from it.
Each line is a JSON object followed by a tab and the CRC32 (8 hex digits) of that JSON text,
then a newline. A line is appended, flushed and fsynced before its episode counts as done,
so a SIGKILL at any moment loses at most the episodes in flight. On open:

- a trailing line without its newline, or whose CRC or JSON does not check, is a torn write:
  it is dropped with a warning and the file truncated to the last good record;
- a bad line in the middle (disk corruption) is skipped with a warning; its episode re-runs;
- a key seen twice keeps its first record (cannot happen with one writer; an exclusive
  ``flock`` on ``.lock`` makes sure there is only one).

Records: ``{"type": "header", "format", "config_hash"}`` first, then ``{"type": "episode",
"key", "episode", "attempts", "errors", "info"}`` for finished episodes and ``{"type":
"failed", "key", "error", "tries"}`` for episodes given up on (retried on a resume).
"""

from __future__ import annotations

import fcntl
import json
import os
import warnings
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any, Self

from simbench.api.records import AttemptRecord, EpisodeRecord

__all__ = [
    "STORE_NAME",
    "EpisodeKey",
    "FailedEpisode",
    "ResultsStore",
    "StoreError",
    "StoredEpisode",
    "TornRecordWarning",
]

STORE_NAME = "results.jsonl"
LOCK_NAME = ".lock"
FORMAT = 1

EpisodeKey = tuple[str, int, int]  # (track, scene, trial)


class StoreError(RuntimeError):
    """The store cannot be used (locked by another run, other configuration)."""


class TornRecordWarning(UserWarning):
    """A torn or corrupt record was dropped from the store."""


@dataclass(frozen=True)
class StoredEpisode:
    key: EpisodeKey
    episode: EpisodeRecord
    attempts: tuple[AttemptRecord, ...]
    errors: dict[int, str] = field(default_factory=dict)  # attempt -> detector error message
    info: dict[str, Any] = field(default_factory=dict)  # worker pid, tries... (not in tables)


@dataclass(frozen=True)
class FailedEpisode:
    key: EpisodeKey
    error: str
    tries: int


def _encode(obj: dict[str, Any]) -> bytes:
    # NaN (score/width of unexecuted attempts) is written as the JSON extension Python reads back.
    text = json.dumps(obj, separators=(",", ":"), sort_keys=True)
    return f"{text}\t{zlib.crc32(text.encode()):08x}\n".encode()


def _decode(line: bytes) -> dict[str, Any] | None:
    """The record of one complete line (without its newline), or None when it does not check."""
    text, sep, crc = line.decode("utf-8", errors="replace").rpartition("\t")
    if not sep or len(crc) != 8 or f"{zlib.crc32(text.encode()):08x}" != crc:
        return None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError:
        return None
    return obj if isinstance(obj, dict) and "type" in obj else None


def _key(raw: Any) -> EpisodeKey:
    track, scene, trial = raw
    return (str(track), int(scene), int(trial))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class ResultsStore:
    """Append-only episode store of one run directory; one writer at a time."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / STORE_NAME
        self.episodes: dict[EpisodeKey, StoredEpisode] = {}
        self.failures: dict[EpisodeKey, FailedEpisode] = {}
        self.config_hash: str | None = None
        self.dropped = 0  # torn / corrupt lines dropped when opening
        self._fh: IO[bytes] | None = None
        self._lock: IO[bytes] | None = None

    # -- opening ----------------------------------------------------------------------------
    def open(self, config_hash: str) -> Self:
        """Lock, load what is there (dropping a torn tail), and get ready to append."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.run_dir / LOCK_NAME, "ab")  # noqa: SIM115 - held while the run lasts
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            self._lock = None
            raise StoreError(f"another simbench run is writing to {self.run_dir}") from None
        new = not self.path.exists()
        good_end = self._load() if not new else 0
        if self.config_hash not in (None, config_hash):
            self.close()
            raise StoreError(f"{self.path} holds results of configuration {self.config_hash}, "
                             f"not {config_hash}")
        self._fh = open(self.path, "ab")  # noqa: SIM115 - appended to while the run lasts
        if not new and self._fh.tell() != good_end:
            self._fh.truncate(good_end)  # drop the torn tail so the next line starts clean
            os.fsync(self._fh.fileno())
        if self.config_hash is None:
            self._append({"type": "header", "format": FORMAT, "config_hash": config_hash})
            self.config_hash = config_hash
        if new:
            _fsync_dir(self.run_dir)  # the file's directory entry must survive a crash too
        return self

    def _load(self) -> int:
        """Read every record; returns the byte offset where appending must resume."""
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        tail = lines.pop()  # bytes after the last newline: a write cut short
        end, pos = len(data) - len(tail), 0
        for i, line in enumerate(lines):
            record = _decode(line)
            if record is not None:
                self._ingest(record)
            elif i == len(lines) - 1 and not tail:
                self._drop("torn trailing record")
                end = pos
            else:  # keep it in place; only its episode is lost
                self._drop(f"corrupt record at byte {pos}")
            pos += len(line) + 1
        if tail:
            self._drop(f"torn trailing record ({len(tail)} bytes without a newline)")
        return end

    def _drop(self, what: str) -> None:
        self.dropped += 1
        warnings.warn(f"{self.path}: {what} dropped; its episode will run again", TornRecordWarning,
                      stacklevel=3)

    def _ingest(self, rec: dict[str, Any]) -> None:
        kind = rec["type"]
        if kind == "header":
            self.config_hash = str(rec.get("config_hash"))
            return
        key = _key(rec["key"])
        if key in self.episodes:
            if kind == "episode":
                warnings.warn(f"{self.path}: duplicate record of episode {key} ignored", TornRecordWarning,
                              stacklevel=3)
            return
        if kind == "episode":
            self.failures.pop(key, None)
            self.episodes[key] = StoredEpisode(
                key=key, episode=EpisodeRecord(**rec["episode"]),
                attempts=tuple(AttemptRecord(**a) for a in rec["attempts"]),
                errors={int(k): str(v) for k, v in rec.get("errors", {}).items()},
                info=dict(rec.get("info", {})))
        elif kind == "failed":
            self.failures[key] = FailedEpisode(key=key, error=str(rec["error"]), tries=int(rec["tries"]))

    # -- appending --------------------------------------------------------------------------
    def _append(self, record: dict[str, Any]) -> None:
        if self._fh is None:
            raise StoreError("store is not open")
        self._fh.write(_encode(record))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add_episode(self, stored: StoredEpisode) -> None:
        """Append a finished episode durably; it then counts as done."""
        if stored.key in self.episodes:
            raise StoreError(f"episode {stored.key} is already stored")
        self._append({"type": "episode", "key": list(stored.key), "episode": asdict(stored.episode),
                      "attempts": [asdict(a) for a in stored.attempts],
                      "errors": {str(k): v for k, v in stored.errors.items()}, "info": stored.info})
        self.failures.pop(stored.key, None)
        self.episodes[stored.key] = stored

    def add_failure(self, failed: FailedEpisode) -> None:
        """Append an episode given up on (a resume tries it again)."""
        self._append({"type": "failed", "key": list(failed.key), "error": failed.error,
                      "tries": failed.tries})
        self.failures[failed.key] = failed

    def close(self) -> None:
        for fh in (self._fh, self._lock):
            if fh is not None:
                fh.close()
        self._fh = self._lock = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
