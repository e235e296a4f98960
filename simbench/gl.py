"""MuJoCo's offscreen GL backend, chosen before mujoco is imported (stdlib only).

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, so the choice is made here:

1. when ``MUJOCO_GL`` is unset, :func:`default_gl` picks EGL (Mesa's renders on a headless
   CPU machine, NVIDIA's on a GPU one), or OSMesa when only OSMesa is installed
   (``simbench/__init__``);
2. before a command that renders (``run``, ``bench``, ``scene``, ``dataset generate``),
   :func:`ensure_renders` checks that EGL, when it is the backend, can create a context, by
   rendering a tiny model in a subprocess (about half a second). When it cannot (no device,
   a broken driver) and OSMesa can, it switches to OSMesa and says so in one line; when
   neither can, it says what failed and points to ``simbench doctor``. Any other backend
   set in ``MUJOCO_GL`` (``osmesa``, ``glfw``) is used as it is.

Worker processes inherit the environment, so they render with the same backend.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable

__all__ = ["BACKENDS", "FIXES", "GLUnavailable", "default_gl", "ensure_renders", "probe"]

BACKENDS = ("egl", "osmesa")
FIXES = {
    "egl": "install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libgl1) or an NVIDIA driver",
    "osmesa": "install OSMesa (Debian/Ubuntu: apt-get install libosmesa6)",
}

# A box under a light, or the model at ``xml_path``; rendered once, then ``n`` timed frames.
_PROBE = r"""
import sys, time, mujoco
path = sys.argv[1]
xml = ('<mujoco><worldbody><light pos="0 0 2"/><geom type="box" size=".1 .1 .1"/></worldbody></mujoco>')
model = mujoco.MjModel.from_xml_path(path) if path else mujoco.MjModel.from_xml_string(xml)
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
r = mujoco.Renderer(model, {h}, {w})
r.update_scene(data); r.render()
t0 = time.perf_counter()
for _ in range({n}):
    r.update_scene(data); r.render()
print(f"{{(time.perf_counter() - t0) / max({n}, 1) * 1e3:.1f}}")
r.close()
"""


class GLUnavailable(RuntimeError):
    """No offscreen GL backend can render on this machine."""


def default_gl(find_library: Callable[[str], str | None] | None = None) -> str:
    """The backend to use when ``MUJOCO_GL`` is unset: ``egl``, or ``osmesa`` when no EGL
    library is installed but OSMesa is."""
    if find_library is None:
        from ctypes.util import find_library
    if find_library("EGL") is None and find_library("OSMesa") is not None:
        return "osmesa"
    return "egl"


def probe(backend: str, xml_path: str = "", width: int = 64, height: int = 48, frames: int = 0,
          timeout: float = 120.0) -> tuple[bool, str]:
    """Render with ``backend`` in a fresh interpreter: (works, ms per frame or the error's last line)."""
    env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
    code = _PROBE.format(w=width, h=height, n=frames)
    try:
        r = subprocess.run([sys.executable, "-c", code, xml_path], env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f"timed out after {timeout:.0f} s"
    if r.returncode == 0:
        return True, r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
    lines = [ln.strip() for ln in r.stderr.strip().splitlines() if ln.strip()]
    return False, lines[-1][:200] if lines else f"exit status {r.returncode}"


def ensure_renders(probe_fn: Callable[[str], tuple[bool, str]] | None = None,
                   find_library: Callable[[str], str | None] | None = None) -> str:
    """The backend this process will render with, checked when it is EGL; returns ``MUJOCO_GL``.

    Raises :class:`GLUnavailable` (one line) when neither EGL nor OSMesa renders. Once mujoco
    is imported the backend is fixed, so nothing is checked then.
    """
    current = os.environ.get("MUJOCO_GL", "")
    if current != "egl" or "mujoco" in sys.modules:
        return current
    probe_fn = probe_fn or probe
    ok, why = probe_fn("egl")
    if ok:
        return "egl"
    if find_library is None:
        from ctypes.util import find_library
    failures = [f"egl: {why}"]
    if find_library("OSMesa") is not None:
        ok, osmesa_why = probe_fn("osmesa")
        if ok:
            os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = "osmesa"
            print(f"simbench: EGL cannot render here ({why}); rendering with OSMesa (slower; see `simbench doctor`)",
                  file=sys.stderr)
            return "osmesa"
        failures.append(f"osmesa: {osmesa_why}")
    raise GLUnavailable("no offscreen GL backend renders (" + "; ".join(failures) + "); "
                        "run `simbench doctor` for the fix")
