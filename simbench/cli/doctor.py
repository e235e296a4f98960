"""``simbench doctor``: can this machine run simbench, and if not, the one thing to fix.

Offscreen rendering is what fails on a fresh machine. Each GL backend MuJoCo supports
headless (``egl``, then ``osmesa``) is tried in its own subprocess, since MuJoCo picks its
backend once per process, by rendering the robot model at the suite's resolution; the first
that works is the one to use (``MUJOCO_GL=...``).
"""

from __future__ import annotations

import os
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["doctor"]



def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def doctor() -> tuple[str, int]:
    """The report and its exit status: 0 when a GL backend renders, 1 when none does."""
    from simbench.api.weights import POLICIES_DIR
    from simbench.gl import BACKENDS, FIXES, probe
    from simbench.world.decomposition import cache_root as cache_dir
    from simbench.world.robot import ROBOT_XML
    from simbench.world.suite import SUITES_DIR

    lines = ["simbench doctor",
             f"  python      {sys.version.split()[0]} ({sys.executable})",
             "  packages    " + ", ".join(f"{p} {_version(p)}" for p in
                                          ("simbench", "mujoco", "mink", "numpy", "torch", "ray")),
             f"  CPUs        {os.cpu_count()}",
             f"  MUJOCO_GL   {os.environ.get('MUJOCO_GL', '(unset)')}"]
    works = []
    for backend in BACKENDS:
        ok, what = probe(backend, str(ROBOT_XML), width=640, height=480, frames=5)
        if ok:
            works.append(backend)
            lines.append(f"  GL {backend:<8} ok: {what} ms per 640×480 frame")
        else:
            lines.append(f"  GL {backend:<8} FAILS: {what}")
            lines.append(f"              fix: {FIXES[backend]}")
    paths = {"robot model": ROBOT_XML, "suites": SUITES_DIR, "weights": POLICIES_DIR, "cache": cache_dir()}
    for what, path in paths.items():
        state = "" if Path(path).exists() else "  (missing)"
        lines.append(f"  {what:<11} {path}{state}")
    if works:
        current = os.environ.get("MUJOCO_GL", "egl")
        advice = "" if current in works else f"; set MUJOCO_GL={works[0]}"
        lines.append(f"verdict: ready (rendering with {works[0]}{advice})")
        return "\n".join(lines), 0
    lines.append("verdict: no offscreen GL backend works; apply one fix above (EGL is the faster)")
    return "\n".join(lines), 1
