"""Grasp-frame sampling, grasp NMS and frame conversion shared by the built-in detectors.

Grasp frames follow docs/conventions.md (GraspNet): columns ``x`` approach, ``y`` closing,
``z = x × y``. Approach directions come from above the table: world −z tilted by ``φ``
toward azimuth ``α``, ``a = (sin φ cos α, sin φ sin α, −cos φ)``; the closing axis turns
in the plane ⊥ ``a`` by the in-plane angle ``θ ∈ [0, π)`` (``θ + π`` is the same two-finger
grasp with the pads swapped, :func:`simbench.api.grasps.flip_about_approach`).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GraspSet

__all__ = [
    "approach_directions",
    "grasp_nms",
    "grasp_rotations",
    "lazy_grasp_nms",
    "rotation_angle",
    "to_camera_graspset",
]

FloatArray = NDArray[np.float64]


def approach_directions(tilts_deg: Sequence[float] = (15.0, 30.0),
                        n_azimuths: int = 4, azimuth_offset_deg: float = 0.0) -> FloatArray:
    """``(1 + len(tilts)·n_azimuths, 3)`` unit approach vectors: straight down, then tilted."""
    dirs = [np.array([0.0, 0.0, -1.0])]
    for k, tilt in enumerate(tilts_deg):
        phi = np.deg2rad(tilt)
        # Stagger the azimuths of successive tilt rings so they cover more directions.
        offset = np.deg2rad(azimuth_offset_deg) + k * np.pi / max(n_azimuths, 1)
        for j in range(n_azimuths):
            alpha = offset + 2 * np.pi * j / n_azimuths
            dirs.append(np.array([np.sin(phi) * np.cos(alpha), np.sin(phi) * np.sin(alpha),
                                  -np.cos(phi)]))
    return np.asarray(dirs)


def grasp_rotations(approaches: FloatArray, n_angles: int) -> FloatArray:
    """``(A·n_angles, 3, 3)`` rotations ``[x | y | z]``, approach-major order.

    For each approach ``a`` the in-plane basis is ``e1 = normalise(ẑ × a)`` (horizontal;
    world x for a straight-down approach) and ``e2 = a × e1``; then
    ``y(θ) = cos θ e1 + sin θ e2``, ``θ = kπ/n_angles`` and ``z = a × y``.
    """
    a = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    e1 = np.cross(np.array([0.0, 0.0, 1.0]), a)
    small = np.linalg.norm(e1, axis=1) < 1e-9  # vertical approach: e1 = world x
    e1[small] = [1.0, 0.0, 0.0]
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(a, e1)
    th = np.pi * np.arange(n_angles) / n_angles
    y = (np.cos(th)[None, :, None] * e1[:, None] + np.sin(th)[None, :, None] * e2[:, None])
    x = np.broadcast_to(a[:, None], y.shape)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1).reshape(-1, 3, 3)


def rotation_angle(Ra: FloatArray, Rb: FloatArray, symmetric: bool = True) -> FloatArray:
    """Geodesic angle ``acos((tr(Raᵀ Rb) − 1)/2)`` between rotations (leading axes broadcast).

    With ``symmetric`` the smaller of the angles to ``Rb`` and to ``Rb·diag(1, −1, −1)``
    (the same parallel-jaw grasp with its fingers swapped).
    """
    tr = np.einsum("...ji,...ji->...", Ra, Rb)
    ang = np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))
    if symmetric:
        # tr(Raᵀ Rb F) with F = diag(1, −1, −1): flip the sign of columns 1 and 2 of Rb.
        trf = (np.einsum("...j,...j->...", Ra[..., :, 0], Rb[..., :, 0])
               - np.einsum("...j,...j->...", Ra[..., :, 1], Rb[..., :, 1])
               - np.einsum("...j,...j->...", Ra[..., :, 2], Rb[..., :, 2]))
        ang = np.minimum(ang, np.arccos(np.clip((trf - 1) / 2, -1.0, 1.0)))
    return ang


def _greedy_nms(R: FloatArray, t: FloatArray, scores: FloatArray, dist: float, angle_deg: float,
                max_keep: int | None, pending: NDArray[np.bool_] | None = None,
                max_reached: int = 0) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Greedy NMS in order of ``scores`` (stable): the kept indices, and the ``pending``
    grasps it reached unsuppressed (at most ``max_reached``; it stops there). A pending
    grasp's score is only an upper bound: one reached is neither kept nor suppresses others."""
    order = np.argsort(-np.asarray(scores), kind="stable")
    R, t = np.asarray(R)[order], np.asarray(t)[order]
    wait = np.zeros(len(order), dtype=bool) if pending is None else np.asarray(pending)[order]
    alive = np.ones(len(order), dtype=bool)
    keep: list[int] = []
    reached: list[int] = []
    lim = np.deg2rad(angle_deg)
    for i in range(len(order)):
        if not alive[i]:
            continue
        if wait[i]:
            reached.append(i)
            if len(reached) >= max_reached:
                break
            continue
        keep.append(i)
        if max_keep is not None and len(keep) >= max_keep:
            break
        rest = np.flatnonzero(alive[i + 1:]) + i + 1
        if rest.size == 0:
            break
        near = np.linalg.norm(t[rest] - t[i], axis=1) < dist
        cand = rest[near]
        if cand.size:
            alive[cand[rotation_angle(R[i][None], R[cand]) < lim]] = False
    return order[np.asarray(keep, dtype=np.intp)], order[np.asarray(reached, dtype=np.intp)]


def grasp_nms(R: FloatArray, t: FloatArray, scores: FloatArray, dist: float = 0.03,
              angle_deg: float = 30.0, max_keep: int | None = None) -> NDArray[np.intp]:
    """Greedy grasp NMS (GraspNet-1Billion: 3 cm / 30°); kept indices, best score first.

    A grasp is suppressed when a better kept grasp has its centre within ``dist`` *and* its
    rotation within ``angle_deg`` (finger-swap symmetric).
    """
    return _greedy_nms(R, t, scores, dist, angle_deg, max_keep)[0]


def lazy_grasp_nms(R: FloatArray, t: FloatArray, bound: FloatArray,
                   exact: Callable[[NDArray[np.intp]], FloatArray], dist: float = 0.03,
                   angle_deg: float = 30.0, max_keep: int | None = None,
                   batch: int = 128) -> tuple[NDArray[np.intp], FloatArray]:
    """:func:`grasp_nms` of scores ``exact(i)`` that cost to compute, known ``≤ bound``:
    the same kept indices, and the scores, exact at every grasp it had to compute.

    NMS runs on the bounds; the first ``batch`` grasps still bounded that it reaches
    unsuppressed get their exact scores, and it runs again, until it reaches none: then
    every grasp it kept has its exact score and every bounded one was suppressed by kept
    ones at its bound's place, so at its exact, later place too (more are kept by then).
    The grasps NMS suppresses are never computed. Needs ``bound ≥ 0``
    and ``0 ≤ exact ≤ bound``, as for a score times a factor in [0, 1]; otherwise every score
    is computed.
    """
    scores = np.asarray(bound, dtype=np.float64).copy()
    if np.any(scores < 0):
        scores = np.asarray(exact(np.arange(len(scores))), dtype=np.float64)
        return grasp_nms(R, t, scores, dist, angle_deg, max_keep), scores
    pending = np.ones(len(scores), dtype=bool)
    while True:
        keep, reached = _greedy_nms(R, t, scores, dist, angle_deg, max_keep, pending, batch)
        if reached.size == 0:
            return keep, scores
        scores[reached] = exact(reached)
        pending[reached] = False


def to_camera_graspset(world_T_cam: FloatArray, R_world: FloatArray, t_world: FloatArray,
                       scores: FloatArray, widths: FloatArray, depths: FloatArray,
                       object_ids: FloatArray | int = -1,
                       height: float = 0.022) -> GraspSet:
    """Camera-frame GraspSet from world grasps: ``cam_T_grasp = cam_T_world · world_T_grasp``.

    ``height`` (the finger extent along ``z``) defaults to the 2F-85 pad width.
    """
    T = np.asarray(world_T_cam, dtype=np.float64)
    Rc = T[:3, :3].T
    R_cam = np.einsum("ij,njk->nik", Rc, np.asarray(R_world).reshape(-1, 3, 3))
    t_cam = (np.asarray(t_world).reshape(-1, 3) - T[:3, 3]) @ Rc.T
    # Re-orthonormalise against float drift so validate() (tolerance 1e-4) always passes.
    u, _, vt = np.linalg.svd(R_cam)
    R_cam = u @ vt
    return GraspSet.from_components(scores, widths, R_cam, t_cam, depths=depths, heights=height,
                                    object_ids=object_ids)
