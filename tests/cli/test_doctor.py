"""`simbench doctor`: what renders is found, what fails says how to fix it."""

from __future__ import annotations

import os
import subprocess
import sys


def test_doctor_reports_a_working_backend_and_a_fix_for_a_broken_one() -> None:
    ok = subprocess.run([sys.executable, "-m", "simbench", "doctor"], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "GL egl      ok:" in ok.stdout and "verdict: ready (rendering with egl" in ok.stdout
    # A broken EGL (no vendor library to load): reported with its fix, and the exit status says so
    # unless another backend works.
    env = {**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json"}
    bad = subprocess.run([sys.executable, "-m", "simbench", "doctor"], capture_output=True, text=True, timeout=300,
                         env=env)
    assert "GL egl      FAILS:" in bad.stdout and "fix: install Mesa's EGL" in bad.stdout
    assert bad.returncode == (0 if "GL osmesa   ok:" in bad.stdout else 1)
