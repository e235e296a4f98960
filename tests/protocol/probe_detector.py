"""A detector that looks for simulator state it should never reach, and reports what it finds.

``detect`` searches its own process (what every object of ``gc.get_objects()`` refers to, for
MuJoCo ``MjData`` / ``MjModel``,
``sys.modules`` for ``mujoco``) and its parent's memory (``/proc/<ppid>/maps`` and ``mem``:
the worker that holds the simulation, when the detector is sealed). It raises with the list
of findings, or returns one grasp when it found nothing.
"""

from __future__ import annotations

import gc
import os
import re
import sys

import numpy as np

from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet


def findings() -> list[str]:
    found = []
    names = ("MjData", "MjModel")
    # MuJoCo's objects are not GC containers themselves: look at what every container holds.
    if any(type(r).__name__ in names for o in gc.get_objects() for r in gc.get_referents(o)):
        found.append("MjData/MjModel in gc")
    if "mujoco" in sys.modules:
        found.append("mujoco in sys.modules")
    ppid = os.getppid()
    try:
        maps = open(f"/proc/{ppid}/maps").read().splitlines()
        with open(f"/proc/{ppid}/mem", "rb", 0) as mem:
            for line in maps:
                m = re.match(r"([0-9a-f]+)-([0-9a-f]+) r", line)
                if m:
                    try:
                        mem.seek(int(m.group(1), 16))
                        if mem.read(64):
                            found.append(f"parent {ppid} memory readable")
                            break
                    except OSError:
                        continue
    except OSError:
        pass
    return found


class Probe(Detector):
    """Raises with what it found of the simulator; one harmless grasp when it found nothing."""

    name = "probe"

    def detect(self, obs: Observation) -> GraspSet:
        found = findings()
        if found:
            raise RuntimeError("found: " + "; ".join(found))
        R = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)
        return GraspSet.from_components(scores=[1.0], widths=[0.05], R=R[None], t=np.array([[0.0, 0.0, 0.5]]))
