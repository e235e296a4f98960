"""Serve a simbench detector (built-in, plug-in or ``module:Class``) over the detector protocol.

    python -m simbench.protocol.host SPEC [--listen ADDR]
    simbench serve-detector SPEC [--listen ADDR]          (the same, from the CLI)

Each connection gets its own detector instance, built from ``SPEC`` with the registry, so a
served detector plays exactly the episodes it plays in-process. ``--sealed`` runs start this
module in a fresh interpreter: it imports the registry and the detector, never the simulator.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from simbench import __version__
from simbench.api.detector import Observation
from simbench.api.registry import get_detector
from simbench.protocol.wire import ADDRESS_ENV, Frame, serve

__all__ = ["HostedDetector", "main"]


class HostedDetector:
    """A registry detector behind the protocol: frames in, GraspNet rows out."""

    version = __version__

    def __init__(self, spec: str) -> None:
        self.detector = get_detector(spec)
        self.name = getattr(self.detector, "name", spec)
        self.needs_privileged = bool(getattr(self.detector, "needs_privileged", False))

    def reset(self, seed: int) -> None:
        self.detector.reset(seed)

    def detect(self, frame: Frame) -> np.ndarray:
        # Writable copies: an in-process detector gets the harness's own (writable) arrays.
        obs = Observation(rgb=frame.rgb.copy(), depth=frame.depth.copy(), K=frame.K.copy(),
                          world_T_cam=frame.world_T_cam.copy())
        return np.asarray(self.detector.detect(obs).array)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="simbench serve-detector", description=__doc__.split("\n")[0])
    ap.add_argument("spec", help="detector: a registered name, NAME[key=value;...], or module:Class")
    ap.add_argument("--listen", default=None, help=f"unix:/path or tcp:HOST:PORT (default ${ADDRESS_ENV})")
    args = ap.parse_args(argv)
    HostedDetector(args.spec)  # fail now, not at the first connection, on a bad spec

    def factory() -> Any:
        return HostedDetector(args.spec)

    serve(factory, args.listen)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
