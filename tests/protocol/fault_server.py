"""A detector server for the protocol's fault tests, built on the one-file client alone.

    python fault_server.py MODE      (address from $SIMBENCH_DETECTOR_ADDRESS, as exec: sets it)

It imports ``wire.py`` by path, as a detector in an environment without simbench would, and
returns one top-down grasp below the image centre; MODE makes it misbehave:
``crash3`` exits on every third detect call, ``hang2`` never answers the second call,
``garbage2`` answers the second with bytes that are not a message, ``shape`` returns (1, 5)
rows, ``version`` speaks protocol version 99, ``ok`` behaves.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "simbench" / "protocol"))
import wire  # noqa: E402

MODE = sys.argv[1] if len(sys.argv) > 1 else "ok"
if MODE == "version":
    wire.VERSION = 99


class Faulty:
    name = f"faulty-{MODE}"
    version = "1"

    def __init__(self) -> None:
        self.calls = 0
        self.seed = 0

    def reset(self, seed: int) -> None:
        self.seed = seed

    def detect(self, frame: wire.Frame) -> np.ndarray:
        self.calls += 1
        if MODE == "crash3" and self.calls % 3 == 0:
            os._exit(3)
        if MODE == "hang2" and self.calls == 2:
            time.sleep(3600)
        if MODE == "shape":
            return np.zeros((1, 5))
        row = np.zeros(17)
        z = float(np.median(frame.depth[frame.depth > 0]))
        row[0], row[1], row[2], row[3] = 1.0 / (1 + self.seed % 7), 0.05, 0.02, 0.02
        row[4:13] = [0, 1, 0, 0, 0, 1, 1, 0, 0]  # approach = camera z, closing = camera x
        row[13:16] = [0.0, 0.0, z]
        return row[None]


if MODE == "garbage2":
    real = wire.send_message

    def send_message(sock, header, arrays=None):  # type: ignore[no-untyped-def]
        if header.get("type") == "grasps" and getattr(send_message, "n", 0) == 1:
            sock.sendall(b"\x00garbage, not a message" * 4)
            return
        send_message.n = getattr(send_message, "n", 0) + (header.get("type") == "grasps")  # type: ignore[attr-defined]
        real(sock, header, arrays)

    wire.send_message = send_message

wire.serve(Faulty)
