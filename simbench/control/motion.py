"""Cartesian motions of the tool-centre point: straight lines and SLERP at bounded speed.

A segment from pose A to pose B moves the position along the straight line and the rotation
along the geodesic (SLERP, R(s) = R_A · exp(s · log(R_Aᵀ R_B))), both parametrised by one phase
s ∈ [0, 1] with a smooth (minimum-jerk) time law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/T
(Flash & Hogan 1985). The duration T is the smallest that keeps the peak speeds under the
limits: the minimum-jerk profile peaks at ds/dτ = 1.875 (at τ = ½), so
T = 1.875 · max(‖Δp‖ / v_max, Δθ / ω_max). Its peak acceleration is 5.77 · Δ / T².

The translate-then-rotate approach of GA-Grasp Appendix A.4 (docs/references.md) is three
segments: translate to the pre-grasp point keeping the initial orientation, rotate in place to
the grasp orientation, then advance along the approach axis to the grasp pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from simbench.api.grasps import pose_matrix

MIN_JERK_PEAK = 1.875  # peak/mean speed ratio of the minimum-jerk profile


@dataclass(frozen=True)
class SpeedLimits:
    """Peak Cartesian speeds of the TCP (m/s, rad/s).

    The Panda's Cartesian limits are 1.7 m/s and 2.5 rad/s (Franka datasheet); free moves use
    about half. A pure wrist turn is joint 7 alone, capped by the IK's joint-speed limit
    (80 % of the datasheet's 2.61 rad/s = 2.09 rad/s), so ``angular`` stays just below it.
    ``approach`` is the advance onto the object (contact-rich: the pads pass 1 cm from it;
    tracking error there measured < 2 mm). ``lift`` carries the object up 20 cm: its peak
    acceleration is 5.77 · 0.2 m / (1.875 · 0.2 / 0.35)² ≈ 1 m/s², well inside what a 100 N
    grip holds (a 0.5 kg object needs 2 · μ · F ≥ m (g + a): 5.4 N ≪ 2 · 0.8 · 100 N). The
    0.8 m/s transfer to the bin peaks at ~2 m/s² (measured: no slip of 0.1–0.5 kg objects).
    Together these make one pick-and-place ~6–9 s of simulated time (measured).
    """

    linear: float = 0.8
    angular: float = 2.0
    approach: float = 0.20
    lift: float = 0.35


def _rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """exp of a rotation vector (3×3), faster than scipy for one vector."""
    theta = float(np.linalg.norm(rotvec))
    if theta < 1e-12:
        return np.eye(3)
    k = rotvec / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * (K @ K)


def min_jerk(tau: float) -> float:
    """Phase s(τ) of the minimum-jerk profile, τ clamped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


@dataclass(frozen=True)
class Segment:
    """A straight-line/SLERP move between two 4×4 poses."""

    start: np.ndarray
    end: np.ndarray
    duration: float
    name: str = ""
    _rotvec: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        rel = self.start[:3, :3].T @ self.end[:3, :3]
        object.__setattr__(self, "_rotvec", Rotation.from_matrix(rel).as_rotvec())

    @staticmethod
    def between(start: np.ndarray, end: np.ndarray, linear_speed: float, angular_speed: float,
                name: str = "") -> Segment:
        dp = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
        dR = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3])
        dtheta = float(np.linalg.norm(dR.as_rotvec()))
        duration = MIN_JERK_PEAK * max(dp / linear_speed, dtheta / angular_speed, 1e-3)
        return Segment(start=start, end=end, duration=duration, name=name)

    @property
    def length(self) -> tuple[float, float]:
        """(distance m, angle rad) covered by the segment."""
        return float(np.linalg.norm(self.end[:3, 3] - self.start[:3, 3])), float(np.linalg.norm(self._rotvec))

    def at(self, t: float) -> np.ndarray:
        """The pose at time ``t`` seconds into the segment (clamped)."""
        s = min_jerk(t / self.duration)
        R = self.start[:3, :3] @ _rodrigues(s * self._rotvec)
        p = (1 - s) * self.start[:3, 3] + s * self.end[:3, 3]
        return pose_matrix(R, p)


def translate_then_rotate(start: np.ndarray, pregrasp: np.ndarray, grasp: np.ndarray,
                          limits: SpeedLimits) -> list[Segment]:
    """The GA-Grasp Appendix A.4 approach: translate (orientation kept), rotate, advance."""
    translated = pose_matrix(start[:3, :3], pregrasp[:3, 3])
    return [
        Segment.between(start, translated, limits.linear, limits.angular, "translate"),
        Segment.between(translated, pregrasp, limits.linear, limits.angular, "rotate"),
        Segment.between(pregrasp, grasp, limits.approach, limits.angular, "advance"),
    ]
