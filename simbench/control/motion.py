"""Cartesian motions of the tool-centre point: straight lines and SLERP at bounded speed.

A segment from pose A to pose B moves the position along the straight line and the rotation
along the geodesic (SLERP), both parametrised by one phase s ∈ [0, 1] with a smooth
(minimum-jerk) time law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/T. The duration T is the smallest
that keeps the peak speeds under the limits: the minimum-jerk profile peaks at 1.875× the
mean speed, so T = 1.875 · max(‖Δp‖ / v_max, Δθ / ω_max).

The translate-then-rotate approach of seed 000 A.4 is three segments: translate to the
pre-grasp point keeping the initial orientation, rotate in place to the grasp orientation,
then advance along the approach axis to the grasp pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

MIN_JERK_PEAK = 1.875  # peak/mean speed ratio of the minimum-jerk profile


@dataclass(frozen=True)
class SpeedLimits:
    """Cartesian speed bounds of the TCP (m/s, rad/s)."""

    linear: float = 0.25
    angular: float = 1.0
    approach: float = 0.08  # the last, contact-rich stretch to the grasp and the lift start


def pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


@dataclass(frozen=True)
class Segment:
    """A straight-line/SLERP move between two 4×4 poses."""

    start: np.ndarray
    end: np.ndarray
    duration: float
    name: str = ""

    @staticmethod
    def between(start: np.ndarray, end: np.ndarray, linear_speed: float, angular_speed: float,
                name: str = "") -> "Segment":
        dp = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
        dR = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3])
        dtheta = float(np.linalg.norm(dR.as_rotvec()))
        duration = MIN_JERK_PEAK * max(dp / linear_speed, dtheta / angular_speed, 1e-3)
        return Segment(start=start, end=end, duration=duration, name=name)

    def at(self, t: float) -> np.ndarray:
        """The pose at time ``t`` seconds into the segment (clamped)."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        rots = Rotation.from_matrix(np.stack([self.start[:3, :3], self.end[:3, :3]]))
        R = Slerp([0.0, 1.0], rots)([s]).as_matrix()[0]
        p = (1 - s) * self.start[:3, 3] + s * self.end[:3, 3]
        return pose(R, p)


def translate_then_rotate(start: np.ndarray, pregrasp: np.ndarray, grasp: np.ndarray,
                          limits: SpeedLimits) -> list[Segment]:
    """The seed 000 A.4 approach: translate (orientation kept), rotate, advance."""
    translated = pose(start[:3, :3], pregrasp[:3, 3])
    return [
        Segment.between(start, translated, limits.linear, limits.angular, "translate"),
        Segment.between(translated, pregrasp, limits.linear, limits.angular, "rotate"),
        Segment.between(pregrasp, grasp, limits.approach, limits.angular, "advance"),
    ]
