"""Grasps from an object's extracted top plane: the corner construction of Yin et al. (§2.3).

Yin et al. (2022, Fig. 4; docs/references.md) take the four corners ``Pa, Pb, Pc, Pd`` of the top
plane, ``ab`` a long side and ``ac`` a short side, and sets

    V_ab = Pb − Pa,   V_ac = Pc − Pa,   V = V_ab × V_ac      (approach, "into the screen")
    θ = arctan((y_a − y_b) / (x_a − x_b))                   (in-plane angle of the long side)
    W = ‖Pa − Pc‖                                           (opening: across the long sides)

with the grasp at the plane's centre. Here the corners are those of the minimum-area
rectangle (``cv2.minAreaRect``) of the plane's inliers projected into the plane (the paper
reads them off the image and back-projects them; the result is the same rectangle). In the
GraspNet frame (docs/conventions.md): ``x = V/‖V‖`` (flipped by reordering the corners, a↔b, c↔d,
until it points away from the camera), ``y = V_ac/‖V_ac‖`` (closing, across the long
sides), ``z = x × y``.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.detectors.hudr.planes import RANSAC_T, Plane, ransac_plane

__all__ = ["MAX_TILT_DEG", "PlaneGrasp", "corner_grasp", "plane_rectangle", "top_plane", "toward_vertical"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlaneGrasp:
    """The paper's grasp elements: rotation ``R = [x | y | z]``, centre, θ (rad), W (m)."""

    R: FloatArray
    centre: FloatArray
    theta: float
    width: float
    long_side: float


def plane_basis(normal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``e1, e2`` spanning the plane ⊥ ``normal``."""
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def plane_rectangle(points: FloatArray, plane: Plane) -> FloatArray:
    """Corners ``(4, 3)`` ``[Pa, Pb, Pc, Pd]`` of the min-area rectangle of the inliers.

    Inliers are projected onto the plane (``p − (n·p + d) n``); ``ab`` is a long side,
    ``ac`` the adjacent short side, ``d`` opposite ``a``.
    """
    P = np.asarray(points, dtype=np.float64)[plane.inliers]
    n = plane.normal
    Q = P - plane.distance(P)[:, None] * n
    e1, e2 = plane_basis(n)
    o = Q.mean(0)
    uv = np.stack([(Q - o) @ e1, (Q - o) @ e2], 1)
    # minAreaRect in millimetres (float32 keeps ~1e-4 mm there).
    box = cv2.boxPoints(cv2.minAreaRect((uv * 1000.0).astype(np.float32))) / 1000.0
    corners = o + box[:, :1] * e1 + box[:, 1:] * e2                 # consecutive around
    a, b, c = corners[0], corners[1], corners[3]
    if np.linalg.norm(b - a) < np.linalg.norm(c - a):
        b, c = c, b
    return np.stack([a, b, c, b + c - a])


def corner_grasp(corners: FloatArray, away: FloatArray) -> PlaneGrasp:
    """The paper's construction from ``[Pa, Pb, Pc, Pd]`` (see the module docstring).

    ``away`` is a direction the approach must have a positive component along (the viewing
    direction: into the scene). θ is taken with ``arctan2`` and wrapped to ``[−π/2, π/2)``,
    which equals the paper's ``arctan`` of the slope without its division by zero.
    """
    a, b, c, d = np.asarray(corners, dtype=np.float64)
    V = np.cross(b - a, c - a)
    if V @ away < 0:               # walk the rectangle the other way round: V → −V
        a, b, c, d = b, a, d, c
        V = np.cross(b - a, c - a)
    x = V / np.linalg.norm(V)
    y = (c - a) / np.linalg.norm(c - a)
    y = y - (y @ x) * x
    y /= np.linalg.norm(y)
    R = np.stack([x, y, np.cross(x, y)], axis=1)
    theta = float(np.arctan2(a[1] - b[1], a[0] - b[0]))
    theta = (theta + np.pi / 2) % np.pi - np.pi / 2
    return PlaneGrasp(R=R, centre=(a + b + c + d) / 4, theta=theta,
                      width=float(np.linalg.norm(a - c)), long_side=float(np.linalg.norm(b - a)))


MAX_TILT_DEG = 45.0  # top-plane hypotheses tilted more than this from the table normal are dropped (ours)


def top_plane(points: FloatArray, up: FloatArray, rng: np.random.Generator,
              max_tilt_deg: float = MAX_TILT_DEG, min_inliers: int = 15,
              band: float = 0.02) -> Plane | None:
    """The object's top plane: RANSAC (n = 3, k = 1000, t = 3 mm) facing ``up``.

    The paper runs RANSAC on the whole object (its parts stand or lie with a flat face up).
    On curved, hollow or tall objects seen from above a side wall, an inner wall or a chord
    through a lying cylinder can win, so (ours) RANSAC sees only the top ``band`` (20 mm) of
    the object — points with ``up·p`` within ``band`` of its 98th percentile — and discards
    hypotheses tilted more than ``max_tilt_deg`` from ``up``. Inliers are reported over all
    ``points``; the normal points along ``up``. None below ``min_inliers`` inliers.
    """
    P = np.asarray(points, dtype=np.float64)
    if len(P) < min_inliers:
        return None
    s = P @ up
    top = P[s >= np.percentile(s, 98) - band]
    plane = ransac_plane(top, rng, axis=up, max_angle_deg=max_tilt_deg)
    if plane is None or plane.inliers.size < min_inliers:
        return None
    n, d = (plane.normal, plane.offset) if plane.normal @ up >= 0 else (-plane.normal, -plane.offset)
    inl = np.flatnonzero(np.abs(P @ n + d) < RANSAC_T)
    return Plane(normal=n, offset=d, inliers=inl, sum_distance=plane.sum_distance)


def toward_vertical(pg: PlaneGrasp, up: FloatArray, tilt_deg: float) -> PlaneGrasp | None:
    """``pg`` with its approach turned about its closing axis ``y`` toward ``−up`` until it is
    ``tilt_deg`` from it (or as close as a turn about ``y`` gets); None when ``pg`` is
    within ``tilt_deg + 5°`` already (ours: a second approach for when the arm cannot reach
    the plane's normal, which on glass can tilt up to :data:`MAX_TILT_DEG`).

    With ``d = −up``, ``d⊥ = d − (d·y) y`` (unit ``d̂⊥``) and ``e`` the unit part of ``x``
    normal to ``d̂⊥``: ``x' = cos φ d̂⊥ + sin φ e`` with ``cos φ = cos(tilt) / ‖d⊥‖``, so
    ``x'·d = cos(tilt)``; ``z' = x' × y``.
    """
    x, y = pg.R[:, 0], pg.R[:, 1]
    d = -np.asarray(up, dtype=np.float64)
    if x @ d >= np.cos(np.radians(tilt_deg + 5.0)):
        return None
    d_perp = d - (d @ y) * y
    norm = float(np.linalg.norm(d_perp))
    if norm < 1e-6:
        return None
    d_hat = d_perp / norm
    e = x - (x @ d_hat) * d_hat
    if np.linalg.norm(e) < 1e-9:
        return None
    e /= np.linalg.norm(e)
    phi = np.arccos(min(1.0, np.cos(np.radians(tilt_deg)) / norm))
    x2 = np.cos(phi) * d_hat + np.sin(phi) * e
    R = np.stack([x2, y, np.cross(x2, y)], axis=1)
    return PlaneGrasp(R=R, centre=pg.centre, theta=pg.theta, width=pg.width, long_side=pg.long_side)
