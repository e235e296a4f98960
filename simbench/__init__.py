"""simbench: benchmark robotic grasp detectors in MuJoCo simulation.

Pipeline (one way): scene (world/) -> sensing (sensing/) -> detector (detectors/)
-> executor (control/) -> judge -> results -> report.
"""
import os
import sys

from simbench.gl import default_gl

if "MUJOCO_GL" not in os.environ:  # before anything imports mujoco, which reads it once
    os.environ["MUJOCO_GL"] = default_gl()  # simbench.gl.ensure_renders checks it before rendering
    if os.environ["MUJOCO_GL"] != "egl":
        print("simbench: no EGL library found, rendering with OSMesa (slower; see `simbench doctor`)",
              file=sys.stderr)

__version__ = "0.1.0"
