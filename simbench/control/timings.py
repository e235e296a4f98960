"""Wall time of the executor's work: per attempt, and per phase (``simbench bench attempt``)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["PhaseTiming", "Timings"]


@dataclass
class PhaseTiming:
    """Cost of one executor phase, summed over its runs (``simbench bench attempt``)."""

    count: int = 0  # times the phase was entered
    periods: int = 0  # control periods simulated
    sim_s: float = 0.0
    physics_s: float = 0.0
    ik_s: float = 0.0
    contacts: int = 0  # MuJoCo contacts summed over the control periods

    def add(self, other: PhaseTiming) -> None:
        for f in ("count", "periods", "sim_s", "physics_s", "ik_s", "contacts"):
            setattr(self, f, getattr(self, f) + getattr(other, f))

    @property
    def mean_contacts(self) -> float:
        return self.contacts / self.periods if self.periods else 0.0

    @property
    def realtime(self) -> float:
        """Simulated seconds per physics wall second."""
        return self.sim_s / self.physics_s if self.physics_s > 0 else 0.0



@dataclass
class Timings:
    """Wall time of the last attempt's physics and IK, and per phase (never reset here)."""

    physics_s: float = 0.0
    ik_s: float = 0.0
    phases: dict[str, PhaseTiming] = field(default_factory=dict)
