"""The machine a run is played on, as far as it decides the run's floats.

An episode is a pure function of its seeds *on one machine*: any number of workers, either
backend, and every rerun give the same tables bit for bit. Across CPU models they do not.
OpenBLAS chooses its kernels at run time from the CPU's instruction set (AVX2, AVX-512, …),
and different kernels round differently in the last bits; the physics' own floats part too
(settled scenes ~1e-10 m apart before the first grasp; `results/table4/antipodal-7x50-cpu2/`).
A cluttered, contact-rich episode amplifies those bits: the same code on two CPUs agrees for
the first few attempts of an episode and then plays it differently. The statistics
agree: the table4 7 × 50 `antipodal` run of one code on two CPUs differs by −0.5 [−2.1, +1.1]
points of glass success and −0.1 [−0.8, +0.5] of general success over 700 paired episodes
(`results/table4/cross_cpu_antipodal_7x50.md`). So compare runs from different machines with
`simbench compare` (statistics), and replay an episode (`simbench replay`) on the CPU that
recorded it.

:func:`machine_info` is what the run manifest records; :func:`float_difference` says in one
line why two machines may not give the same floats.
"""
from __future__ import annotations

import os
import platform
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["float_difference", "machine_info"]


def _cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux; ``platform.processor()`` elsewhere)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def _numpy_simd() -> list[str]:
    """The SIMD targets numpy dispatches to on this CPU (``np.show_runtime``'s "found")."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # a numpy without runtime dispatch introspection
        return []
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def machine_info() -> dict[str, Any]:
    """Platform, CPU model, CPU count and numpy's SIMD targets of this machine."""
    return {"platform": platform.platform(), "processor": _cpu_model(), "cpus": os.cpu_count(),
            "simd": _numpy_simd()}


def float_difference(recorded: Mapping[str, Any] | None, current: Mapping[str, Any] | None = None) -> str:
    """Why ``recorded`` (a manifest's ``machine``) and ``current`` (this machine by default)
    may compute different floats, in one line; "" when nothing recorded tells them apart.

    Older manifests record no ``simd`` and an empty ``processor``: then only the platform
    string (kernel build, distribution) can differ, which is reported as a possible cause.
    """
    if not recorded:
        return ""
    now = machine_info() if current is None else current
    for key, what in (("processor", "CPU"), ("simd", "SIMD targets")):
        a, b = recorded.get(key), now.get(key)
        if a and b and a != b:
            return f"recorded on another {what} ({_fmt(a)}; this machine: {_fmt(b)})"
    if recorded.get("platform") and recorded.get("platform") != now.get("platform") and not (
            recorded.get("processor") and recorded.get("simd")):
        return (f"recorded on another machine ({recorded.get('platform')}; this one: {now.get('platform')}), "
                "whose CPU the manifest does not name")
    return ""


def _fmt(value: Any) -> str:
    return " ".join(value) if isinstance(value, list) else str(value)
