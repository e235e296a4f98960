"""The simbench detector protocol, detector side: one file, numpy and the standard library only.

Copy this file next to a detector in any environment (another virtual environment, another
machine, a container) and serve it::

    from wire import serve

    class MyDetector:
        name = "mine"
        def reset(self, seed): ...            # optional: a new episode, seeded
        def detect(self, frame):              # frame.rgb, .depth, .K, .world_T_cam
            return grasps                     # (N, 17) array in the GraspNet layout

    serve(MyDetector, "unix:/tmp/mine.sock")  # or "tcp:0.0.0.0:5555"; None: $SIMBENCH_DETECTOR_ADDRESS

simbench connects as a client (``--detector remote:ADDR`` or ``--detector "exec:python my.py"``).
The format (docs/protocol.md): every message is ``b"SBD1"``, a big-endian uint32 header length,
a UTF-8 JSON header, then the raw bytes of the arrays the header lists as
``[name, dtype, shape]`` (C order, no pickle). Requests: ``hello`` (protocol version),
``reset`` (seed), ``detect`` (rgb uint8 (H, W, 3), depth float32 (H, W) metres with 0 =
invalid, K float64 (3, 3), world_T_cam float64 (4, 4)), ``close``. Replies: ``hello`` (name,
version, needs_privileged, pid), ``ok``, ``grasps`` (grasps float64 (N, 17)), ``error``.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

PROTOCOL = "simbench-detector"
VERSION = 1
MAGIC = b"SBD1"
ADDRESS_ENV = "SIMBENCH_DETECTOR_ADDRESS"
MAX_HEADER = 1 << 20  # bytes
MAX_PAYLOAD = 1 << 28  # bytes: a 4K RGB-D frame is ~60 MB
DTYPES = ("|u1", "<f4", "<f8", "<i4", "<i8", "|b1")

__all__ = ["ADDRESS_ENV", "VERSION", "Frame", "ProtocolError", "connect", "listen", "parse_address",
           "recv_message", "send_message", "serve"]


class ProtocolError(Exception):
    """The peer sent something this protocol does not allow (one-line message)."""


@dataclass(frozen=True)
class Frame:
    """One wrist frame as a detector receives it (the simbench ``Observation`` without ground truth)."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres, 0 = no depth
    K: np.ndarray  # (3, 3) float64 intrinsics
    world_T_cam: np.ndarray  # (4, 4) float64, OpenCV camera frame (x right, y down, z forward)

    @property
    def height(self) -> int:
        return int(self.depth.shape[0])

    @property
    def width(self) -> int:
        return int(self.depth.shape[1])


def parse_address(address: str) -> tuple[int, Any]:
    """``unix:/path`` -> (AF_UNIX, path); ``tcp:HOST:PORT`` or ``HOST:PORT`` -> (AF_INET, (host, port))."""
    if address.startswith("unix:"):
        return socket.AF_UNIX, address[5:]
    rest = address[4:] if address.startswith("tcp:") else address
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"bad detector address {address!r}: use unix:/path or tcp:HOST:PORT")
    return socket.AF_INET, (host or "127.0.0.1", int(port))


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray(n)
    view, got = memoryview(buf), 0
    while got < n:
        k = sock.recv_into(view[got:], n - got)
        if k == 0:
            raise ConnectionError("the peer closed the connection")
        got += k
    return bytes(buf)


def send_message(sock: socket.socket, header: dict[str, Any], arrays: dict[str, np.ndarray] | None = None) -> None:
    """Send one message: the header and the listed arrays as raw C-order bytes."""
    blobs, listing = [], []
    for name, a in (arrays or {}).items():
        a = np.ascontiguousarray(a)
        if a.dtype.str not in DTYPES:
            raise ProtocolError(f"array {name!r}: dtype {a.dtype.str} not allowed")
        listing.append([name, a.dtype.str, list(a.shape)])
        blobs.append(a.tobytes())
    head = json.dumps({**header, "arrays": listing}).encode()
    sock.sendall(MAGIC + struct.pack(">I", len(head)) + head)
    for b in blobs:
        sock.sendall(b)


def recv_message(sock: socket.socket) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Receive one message; raises :class:`ProtocolError` on anything malformed."""
    start = _recv_exact(sock, 8)
    if start[:4] != MAGIC:
        raise ProtocolError(f"not a {PROTOCOL} message (starts with {start[:4]!r})")
    (n,) = struct.unpack(">I", start[4:])
    if n > MAX_HEADER:
        raise ProtocolError(f"header of {n} bytes exceeds {MAX_HEADER}")
    try:
        header = json.loads(_recv_exact(sock, n))
        listing = header.pop("arrays", [])
        assert isinstance(header, dict) and isinstance(header.get("type"), str)
        shapes = [(str(name), np.dtype(str(dt)), tuple(int(s) for s in shape)) for name, dt, shape in listing]
    except (ValueError, TypeError, AssertionError, AttributeError) as exc:
        raise ProtocolError(f"malformed header: {type(exc).__name__}: {exc}") from None
    arrays: dict[str, np.ndarray] = {}
    total = 0
    for name, dt, shape in shapes:
        if dt.str not in DTYPES or any(s < 0 for s in shape):
            raise ProtocolError(f"array {name!r}: dtype {dt.str} or shape {shape} not allowed")
        size = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
        total += size
        if total > MAX_PAYLOAD:
            raise ProtocolError(f"payload exceeds {MAX_PAYLOAD} bytes")
        arrays[name] = np.frombuffer(_recv_exact(sock, size), dtype=dt).reshape(shape)
    return header, arrays


def listen(address: str) -> socket.socket:
    """A listening socket at ``address`` (a stale Unix socket file is replaced)."""
    family, where = parse_address(address)
    srv = socket.socket(family, socket.SOCK_STREAM)
    if family == socket.AF_UNIX:
        if os.path.exists(where):
            os.unlink(where)
    else:
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(where)
    srv.listen(64)
    return srv


def connect(address: str, timeout: float | None = None) -> socket.socket:
    family, where = parse_address(address)
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.settimeout(timeout)
    sock.connect(where)
    if family == socket.AF_INET:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def _grasp_rows(result: Any) -> np.ndarray:
    """A detector's return value as (N, 17) float64 rows (a GraspSet-like ``.array`` is accepted)."""
    rows = np.asarray(getattr(result, "array", result), dtype=np.float64)
    if rows.size == 0:
        return np.zeros((0, 17))
    if rows.ndim != 2 or rows.shape[1] != 17:
        raise ValueError(f"detect() must return (N, 17) grasp rows, got shape {rows.shape}")
    return rows


def _frame(arrays: dict[str, np.ndarray]) -> Frame:
    try:
        rgb, depth, K, T = arrays["rgb"], arrays["depth"], arrays["K"], arrays["world_T_cam"]
    except KeyError as exc:
        raise ProtocolError(f"detect request lacks array {exc}") from None
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or depth.dtype != np.float32 or rgb.shape[:2] != depth.shape \
            or K.shape != (3, 3) or T.shape != (4, 4):
        raise ProtocolError("detect request arrays have the wrong dtypes or shapes")
    return Frame(rgb, depth, K.astype(np.float64), T.astype(np.float64))


def _handle(conn: socket.socket, detector: Any, lock: threading.Lock | None) -> None:
    def guarded(fn: Any, *args: Any) -> Any:
        if lock is None:
            return fn(*args)
        with lock:
            return fn(*args)

    with conn:
        while True:
            try:
                header, arrays = recv_message(conn)
            except (ConnectionError, OSError):
                return
            except ProtocolError as exc:
                send_message(conn, {"type": "error", "message": str(exc)})
                return
            kind = header["type"]
            try:
                if kind == "hello":
                    send_message(conn, {"type": "hello", "protocol": PROTOCOL, "version": VERSION,
                                        "name": str(getattr(detector, "name", "") or type(detector).__name__),
                                        "detector_version": str(getattr(detector, "version", "")),
                                        "needs_privileged": bool(getattr(detector, "needs_privileged", False)),
                                        "pid": os.getpid()})
                    if header.get("version") != VERSION:
                        return  # the client sees our version and gives up with one line
                elif kind == "reset":
                    if hasattr(detector, "reset"):
                        guarded(detector.reset, int(header["seed"]))
                    send_message(conn, {"type": "ok"})
                elif kind == "detect":
                    rows = _grasp_rows(guarded(detector.detect, _frame(arrays)))
                    send_message(conn, {"type": "grasps"}, {"grasps": rows})
                elif kind == "close":
                    send_message(conn, {"type": "ok"})
                    return
                else:
                    send_message(conn, {"type": "error", "message": f"unknown request {kind!r}"})
            except ProtocolError as exc:
                send_message(conn, {"type": "error", "message": str(exc)})
                return
            except Exception as exc:  # noqa: BLE001 - the detector's error goes back as data
                send_message(conn, {"type": "error", "message": f"{type(exc).__name__}: {exc}"})


def serve(detector: Any, address: str | None = None) -> None:
    """Serve ``detector`` at ``address`` (default ``$SIMBENCH_DETECTOR_ADDRESS``) until killed.

    ``detector``: a class or zero-argument factory, called once per connection, so each
    simbench worker gets its own instance and its own random stream (results then match an
    in-process run); or an instance, shared by all connections, its calls serialised.
    """
    address = address or os.environ.get(ADDRESS_ENV)
    if not address:
        raise SystemExit(f"serve: no address given and ${ADDRESS_ENV} is not set")
    srv = listen(address)
    per_connection = isinstance(detector, type) or (callable(detector) and not hasattr(detector, "detect"))
    shared_lock = None if per_connection else threading.Lock()
    while True:
        conn, _ = srv.accept()
        det = detector() if shared_lock is None else detector
        threading.Thread(target=_handle, args=(conn, det, shared_lock), daemon=True).start()
