"""The harness side of the detector protocol: a detector that lives in another process.

- ``exec:CMD ARGS``: the command is started once per worker with
  ``$SIMBENCH_DETECTOR_ADDRESS`` set to a fresh Unix socket it must serve (``wire.serve``
  reads it); it is restarted when it dies, hangs past the detect timeout, or sends garbage.
- ``remote:ADDR``: a server the user runs (``unix:/path`` or ``HOST:PORT``); each worker opens
  its own connection (``simbench serve-detector`` then builds one detector per connection),
  and reconnects after a failure.

Every failure of a call is an exception here, which the episode loop records as a
``detector_error`` attempt with its one-line reason; a failed handshake (no server, wrong
protocol version, a detector that needs ground truth) is a :class:`RemoteDetectorError`
raised when the detector is built, before any episode.

Isolation. The server never sees simulator state: it gets the frame and nothing else, and
a worker with a remote detector marks itself non-dumpable (Linux ``PR_SET_DUMPABLE``), so a
process of the same user cannot read its memory. A started server loses every capability
(the bounding set is dropped before ``exec``), so even a root one cannot read it either.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shlex
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.protocol import wire

__all__ = ["DetectorServerError", "RemoteDetector", "RemoteDetectorError", "sealed_spec"]

CONNECT_TIMEOUT_S = 120.0  # a server's start-up: imports and weights
# Run before the server's own code: drop every capability from the bounding set (root keeps
# its uid but no CAP_SYS_PTRACE), then become the command.
_JAIL = ("import ctypes, os, sys\n"
         "if os.geteuid() == 0:\n"
         "    libc = ctypes.CDLL(None)\n"
         "    for cap in range(64):\n"
         "        libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP\n"
         "os.execvp(sys.argv[1], sys.argv[1:])\n")


class RemoteDetectorError(RuntimeError):
    """The remote detector cannot be used at all (one-line message)."""


class DetectorServerError(RuntimeError):
    """The server answered a request with an error (its detector raised); the stream is intact."""


def sealed_spec(spec: str) -> str:
    """``spec`` served by :mod:`simbench.protocol.host` in a fresh interpreter (``--sealed``)."""
    if spec.startswith(("exec:", "remote:")):
        return spec
    return "exec:" + shlex.join([sys.executable, "-m", "simbench.protocol.host", spec])


def _non_dumpable() -> None:
    """Forbid other processes of this user to read this one's memory (Linux; no-op elsewhere)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(4, 0, 0, 0, 0)  # PR_SET_DUMPABLE = 4


class RemoteDetector(Detector):
    """A detector served over the protocol (module docstring)."""

    needs_privileged = False

    def __init__(self, spec: str) -> None:
        self.spec = spec
        if spec.startswith("exec:"):
            self.command = shlex.split(spec[5:])
            if not self.command:
                raise RemoteDetectorError("exec: needs a command, e.g. exec:python my_detector.py")
            self.address = ""
        elif spec.startswith("remote:"):
            self.command = []
            self.address = spec[7:]
            wire.parse_address(self.address)
        else:
            raise RemoteDetectorError(f"not a remote detector spec: {spec!r}")
        self._proc: subprocess.Popen[bytes] | None = None
        self._dir: str | None = None
        self._sock: socket.socket | None = None
        self._lock = threading.Lock()
        self._busy = False
        self._seed: int | None = None
        self.server: dict[str, Any] = {}
        _non_dumpable()
        self._open()
        self.name = str(self.server.get("name") or spec)

    # -- connection ---------------------------------------------------------------------------
    def _start(self) -> str:
        self._dir = tempfile.mkdtemp(prefix="simbench-det-")
        address = f"unix:{Path(self._dir) / 'detector.sock'}"
        env = {**os.environ, wire.ADDRESS_ENV: address}
        self._proc = subprocess.Popen([sys.executable, "-I", "-c", _JAIL, *self.command], env=env,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
        return address

    def _open(self) -> None:
        address = self._start() if self.command else self.address
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while True:
            try:
                self._sock = wire.connect(address, timeout=CONNECT_TIMEOUT_S)
                break
            except OSError as exc:
                if self._proc is not None and self._proc.poll() is not None:
                    raise RemoteDetectorError(f"detector command exited with status {self._proc.returncode} "
                                              f"before serving: {shlex.join(self.command)}") from None
                if not self.command or time.monotonic() > deadline:
                    raise RemoteDetectorError(f"cannot reach the detector server at {address}: {exc}") from None
                time.sleep(0.05)
        wire.send_message(self._sock, {"type": "hello", "protocol": wire.PROTOCOL, "version": wire.VERSION})
        try:
            hello, _ = wire.recv_message(self._sock)
        except (wire.ProtocolError, ConnectionError, OSError) as exc:
            self._close()
            raise RemoteDetectorError(f"detector server handshake failed: {exc}") from None
        if hello.get("type") != "hello" or hello.get("protocol") != wire.PROTOCOL:
            self._close()
            raise RemoteDetectorError(f"not a {wire.PROTOCOL} server (replied {hello.get('type')!r})")
        if hello.get("version") != wire.VERSION:
            self._close()
            raise RemoteDetectorError(f"detector server speaks {wire.PROTOCOL}/{hello.get('version')}, "
                                      f"simbench speaks /{wire.VERSION}")
        if hello.get("needs_privileged"):
            self._close()
            raise RemoteDetectorError(f"detector {hello.get('name')!r} needs privileged data (ground truth); "
                                      "a sealed or remote detector only ever gets the frame")
        self.server = {k: hello.get(k) for k in ("name", "detector_version", "version", "pid")}
        self._sock.settimeout(None)
        if self._seed is not None:
            self._request({"type": "reset", "seed": self._seed})

    def _close(self) -> None:
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
            self._sock = None
        if self._proc is not None:
            if self._proc.poll() is None:
                with contextlib.suppress(OSError):
                    os.killpg(self._proc.pid, signal.SIGKILL)
            self._proc.wait()
            self._proc = None
        if self._dir is not None:
            with contextlib.suppress(OSError):
                for p in Path(self._dir).iterdir():
                    p.unlink()
                os.rmdir(self._dir)
            self._dir = None

    def _reopen(self) -> None:
        self._close()
        self._open()

    def _request(self, header: dict[str, Any], arrays: dict[str, np.ndarray] | None = None
                 ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        assert self._sock is not None
        wire.send_message(self._sock, header, arrays)
        reply, out = wire.recv_message(self._sock)
        if reply.get("type") == "error":
            raise DetectorServerError(reply.get("message", ""))
        return reply, out

    def _call(self, header: dict[str, Any], arrays: dict[str, np.ndarray] | None = None
              ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """One request; a dead, hung or garbled server is replaced before the next one."""
        with self._lock:
            if self._busy or self._sock is None:  # the last call was abandoned or failed
                self._reopen()
            self._busy = True
            try:
                result = self._request(header, arrays)
            except DetectorServerError:
                self._busy = False  # the server answered with an error: the stream is intact
                raise
            except (wire.ProtocolError, ConnectionError, OSError) as exc:
                status = None
                if self._proc is not None:  # a server that closed the stream is usually exiting
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        status = self._proc.wait(timeout=2.0)
                self._close()
                code = f" (it exited with status {status})" if status is not None else ""
                raise ConnectionError(f"detector server failed{code}: {exc}") from None
            self._busy = False
            return result

    # -- Detector ------------------------------------------------------------------------------
    def reset(self, seed: int) -> None:
        """Re-seed the served detector; replayed after a restart."""
        self._seed = int(seed)
        self._call({"type": "reset", "seed": self._seed})

    def detect(self, obs: Observation) -> GraspSet:
        arrays = {"rgb": np.asarray(obs.rgb, dtype=np.uint8), "depth": np.asarray(obs.depth, dtype=np.float32),
                  "K": np.asarray(obs.K, dtype=np.float64),
                  "world_T_cam": np.asarray(obs.world_T_cam, dtype=np.float64)}
        _, out = self._call({"type": "detect"}, arrays)
        if "grasps" not in out:
            raise wire.ProtocolError("reply lacks the grasps array")
        return GraspSet.coerce(np.array(out["grasps"], dtype=np.float64))

    def cancel(self) -> None:
        """The harness gave up on the running call (detect timeout): kill the server now."""
        if self._busy:
            if self._proc is not None and self._proc.poll() is None:
                with contextlib.suppress(OSError):
                    os.killpg(self._proc.pid, signal.SIGKILL)
            if self._sock is not None:
                with contextlib.suppress(OSError):
                    self._sock.shutdown(socket.SHUT_RDWR)

    def close(self) -> None:
        with contextlib.suppress(OSError, wire.ProtocolError, ConnectionError, DetectorServerError):
            if self._sock is not None and not self._busy:
                self._request({"type": "close"})
        self._close()

    def __del__(self) -> None:
        try:
            self._close()
        except Exception:  # noqa: BLE001 - at interpreter exit modules may be gone
            pass
