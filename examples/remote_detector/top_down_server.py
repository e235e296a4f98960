"""A detector in its own environment: numpy and simbench's one-file client, no simbench.

Copy ``simbench/protocol/wire.py`` next to this file (or anywhere on ``sys.path``), then:

    # in the detector's environment (another venv, container or machine)
    python top_down_server.py --listen tcp:0.0.0.0:5555
    # in simbench's environment
    simbench run --detector remote:HOST:5555 --scenes 1 --trials 1

or let simbench start it once per worker, in that other environment's interpreter:

    simbench run --detector "exec:/path/to/other-venv/bin/python /path/to/top_down_server.py"

It grasps the point nearest the camera straight down, closing along the image x axis (the
README's ``TopDownCentre``, written against the protocol's frame instead of simbench's
``Observation``).
"""

from __future__ import annotations

import argparse

import numpy as np
import wire


class TopDownCentre:
    name = "top_down_centre_remote"
    version = "1.0"

    def detect(self, frame: wire.Frame) -> np.ndarray:
        depth = frame.depth
        v, u = np.unravel_index(np.argmin(np.where(depth > 0, depth, np.inf)), depth.shape)
        z = float(depth[v, u])
        t = z * np.linalg.inv(frame.K) @ np.array([u, v, 1.0])  # back-project the pixel
        t[2] += 0.015  # aim a little below the top surface
        R = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)  # approach = camera z
        # One GraspNet row: score, width, height, depth, R (row-major), t, object id.
        return np.concatenate([[1.0, 0.08, 0.02, 0.02], R.ravel(), t, [-1.0]])[None]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--listen", default=None, help="unix:/path or tcp:HOST:PORT (default $SIMBENCH_DETECTOR_ADDRESS)")
    wire.serve(TopDownCentre, ap.parse_args().listen)
