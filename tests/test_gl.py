"""The offscreen-GL choice: EGL by default, OSMesa when EGL is missing or cannot render, a one-line
error when nothing renders, and any other backend the user set left alone."""

from __future__ import annotations

import os
import subprocess
import sys
from ctypes.util import find_library
from pathlib import Path

import pytest

from simbench.gl import GLUnavailable, default_gl, ensure_renders

BROKEN_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json"}  # libEGL finds no vendor driver
HAVE_BOTH = {"EGL": "libEGL.so.1", "OSMesa": "libOSMesa.so.8"}.get


def test_default_gl_falls_back_to_osmesa_only_without_egl() -> None:
    assert default_gl(HAVE_BOTH) == "egl"
    assert default_gl({"OSMesa": "libOSMesa.so.8"}.get) == "osmesa"
    assert default_gl({}.get) == "egl"  # nothing found: EGL, whose failure doctor explains


def _probes(works: set[str], calls: list[str]):  # type: ignore[no-untyped-def]
    def probe(backend: str) -> tuple[bool, str]:
        calls.append(backend)
        return (True, "1.0") if backend in works else (False, f"{backend} says no")
    return probe


@pytest.fixture
def egl(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    """MUJOCO_GL=egl, and mujoco not imported yet."""
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    return monkeypatch


def test_another_backend_is_used_as_set(egl: pytest.MonkeyPatch) -> None:
    egl.setenv("MUJOCO_GL", "osmesa")
    calls: list[str] = []
    assert ensure_renders(_probes(set(), calls), HAVE_BOTH) == "osmesa" and calls == []


def test_egl_that_renders_is_kept(egl: pytest.MonkeyPatch) -> None:
    calls: list[str] = []
    assert ensure_renders(_probes({"egl", "osmesa"}, calls), HAVE_BOTH) == "egl" and calls == ["egl"]


def test_egl_that_cannot_render_falls_back_to_osmesa(egl: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    calls: list[str] = []
    assert ensure_renders(_probes({"osmesa"}, calls), HAVE_BOTH) == "osmesa"
    assert calls == ["egl", "osmesa"] and os.environ["MUJOCO_GL"] == os.environ["PYOPENGL_PLATFORM"] == "osmesa"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "EGL cannot render here (egl says no); rendering with OSMesa" in err


def test_nothing_renders_is_one_line_naming_each_failure(egl: pytest.MonkeyPatch) -> None:
    with pytest.raises(GLUnavailable, match=r"egl: egl says no; osmesa: osmesa says no\); run `simbench doctor`"):
        ensure_renders(_probes(set(), []), HAVE_BOTH)
    calls: list[str] = []
    with pytest.raises(GLUnavailable):  # OSMesa not installed: not tried
        ensure_renders(_probes(set(), calls), {"EGL": "libEGL.so.1"}.get)
    assert calls == ["egl"]


def _run_with_broken_egl(tmp_path: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MUJOCO_GL": "egl", **BROKEN_EGL}
    env.pop("PYOPENGL_PLATFORM", None)
    cmd = [sys.executable, "-m", "simbench", "run", "--detector", "antipodal", "--suite", "ci", "--track", "general",
           "--scenes", "1", "--trials", "1", "--out", str(tmp_path / "run")]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)


@pytest.mark.skipif(find_library("OSMesa") is None, reason="needs OSMesa installed (apt-get install libosmesa6)")
def test_run_with_broken_egl_renders_with_osmesa(tmp_path: Path) -> None:
    r = _run_with_broken_egl(tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "rendering with OSMesa" in r.stderr and (tmp_path / "run" / "attempts.parquet").exists()


@pytest.mark.skipif(find_library("OSMesa") is not None, reason="OSMesa installed: the run falls back to it")
def test_run_with_broken_egl_and_no_osmesa_is_a_usage_error(tmp_path: Path) -> None:
    r = _run_with_broken_egl(tmp_path)
    assert r.returncode == 2 and not (tmp_path / "run").exists()
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("simbench: error: no offscreen GL backend renders (egl: ") and "simbench doctor" in last
