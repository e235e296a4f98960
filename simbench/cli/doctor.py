"""``simbench doctor``: can this machine run simbench, and if not, the one thing to fix.

Offscreen rendering is what fails on a fresh machine. Each GL backend MuJoCo supports
headless (``egl``, then ``osmesa``) is tried in its own subprocess, since MuJoCo picks its
backend once per process, by rendering the robot model at the suite's resolution; the first
that works is the one to use (``MUJOCO_GL=...``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["doctor"]

BACKENDS = ("egl", "osmesa")
FIXES = {
    "egl": "install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libgl1) or an NVIDIA driver",
    "osmesa": "install OSMesa (Debian/Ubuntu: apt-get install libosmesa6)",
}
_PROBE = r"""
import time, mujoco
from simbench.world import robot
model = mujoco.MjModel.from_xml_path(str(robot.ROBOT_XML))
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
r = mujoco.Renderer(model, 480, 640)
r.update_scene(data); r.render()
t0 = time.perf_counter()
for _ in range(5):
    r.update_scene(data); r.render()
print(f"{(time.perf_counter() - t0) / 5 * 1e3:.1f}")
"""


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def _probe(backend: str) -> tuple[bool, str]:
    """(works, ms per 640×480 frame or the first line of the error)."""
    env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return False, "timed out after 120 s"
    if r.returncode == 0:
        return True, r.stdout.strip()
    lines = [ln.strip() for ln in r.stderr.strip().splitlines() if ln.strip()]
    return False, lines[-1][:200] if lines else f"exit status {r.returncode}"


def doctor() -> tuple[str, int]:
    """The report and its exit status: 0 when a GL backend renders, 1 when none does."""
    from simbench.api.weights import POLICIES_DIR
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
        ok, what = _probe(backend)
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
