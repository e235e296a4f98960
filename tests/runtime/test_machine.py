"""simbench.runtime.machine: what a manifest records of the CPU, and when a replay may diverge."""

from __future__ import annotations

from simbench.runtime.machine import float_difference, machine_info


def test_machine_info_names_the_cpu_and_numpys_simd_targets() -> None:
    info = machine_info()
    assert set(info) == {"platform", "processor", "cpus", "simd"}
    assert isinstance(info["simd"], list) and all(isinstance(t, str) for t in info["simd"])
    assert info["cpus"] >= 1
    assert float_difference(info) == ""  # this machine, as recorded here


def test_float_difference_says_which_part_differs() -> None:
    here = {"platform": "Linux-a", "processor": "CPU A", "cpus": 2, "simd": ["X86_V3", "X86_V4"]}
    assert float_difference(None, here) == "" and float_difference({}, here) == ""
    assert float_difference(dict(here), here) == ""
    assert "CPU (CPU B" in float_difference({**here, "processor": "CPU B"}, here)
    other = float_difference({**here, "simd": ["X86_V3"]}, here)
    assert "SIMD targets (X86_V3; this machine: X86_V3 X86_V4)" in other
    # A manifest of an older simbench names no CPU: only its platform string can tell.
    old = {"platform": "Linux-b", "processor": "", "cpus": 2}
    assert "does not name" in float_difference(old, here)
    assert float_difference({**old, "platform": "Linux-a"}, here) == ""
