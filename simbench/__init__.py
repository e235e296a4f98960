"""simbench: benchmark robotic grasp detectors in MuJoCo simulation.

Pipeline (one way): scene (world/) -> sensing (sensing/) -> detector (detectors/)
-> executor (control/) -> judge -> results -> report.
"""
import os

# Offscreen rendering on a headless CPU machine: Mesa's EGL works everywhere we run.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
