"""simbench: benchmark robotic grasp detectors in MuJoCo simulation.

Pipeline (one way): scene (world/) -> sensing (sensing/) -> detector (detectors/)
-> executor (control/) -> judge -> results -> report.
"""
import os
import sys


def default_gl(find_library=None) -> str:  # type: ignore[no-untyped-def]
    """The offscreen GL backend to use when ``MUJOCO_GL`` is unset: EGL (Mesa's works on a
    headless CPU machine, NVIDIA's on a GPU one), or OSMesa when no EGL library is installed
    but OSMesa is. ``simbench doctor`` tests both by rendering."""
    if find_library is None:
        from ctypes.util import find_library
    if find_library("EGL") is None and find_library("OSMesa") is not None:
        return "osmesa"
    return "egl"


if "MUJOCO_GL" not in os.environ:  # before anything imports mujoco, which reads it once
    os.environ["MUJOCO_GL"] = default_gl()
    if os.environ["MUJOCO_GL"] != "egl":
        print("simbench: no EGL library found, rendering with OSMesa (slower; see `simbench doctor`)",
              file=sys.stderr)

__version__ = "0.1.0"
