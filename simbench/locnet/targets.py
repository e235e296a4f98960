"""LocNet / ViewAngleNet input and training targets from one dataset view (seed 002 §2, §4.1).

Pure numpy functions of a decoded view (``simbench.dataset.storage.read_view``) and its
camera-frame label rows (``view_labels``); no file access, no MuJoCo.

Input (:func:`network_input`)
-----------------------------
The 640×480 frame is reduced by ``SCALE`` = 4 to 160×120 (a CPU-sized choice; the paper
feeds full RealSense frames to a ResNet-50 FPN). Per s×s block: mean RGB/255 − 0.5; mean of
the valid (> 0) **noisy** depth, written relative to the frame's median valid depth in
decimetres ``(d − median)/0.1`` clipped to ±3 (0 where the block has no valid pixel); the
valid fraction.
So 5 channels, ``(5, H/s, W/s)`` float32.

Targets
-------
Labels: GraspNet rows ``[score, width, height, depth, R(9), t(3), id]``, ``t`` the grasp
point. Only **visible** grasp points are kept (:func:`visible_labels`): ``t`` projects
inside the image and lies at most ``tol`` = 3 cm behind the clean first-surface depth there
(the search of :mod:`simbench.locnet.search` moves the gripper point ±2 cm along the ray, so
points deeper than that cannot be reached from the pixel).

* heatmap (:func:`heatmap_target`): at low-res pixel ``p``,
  ``H(p) = max_l s_l · exp(−‖p − p_l‖² / 2σ²)``, ``p_l`` the label's projected centre,
  ``s_l`` its score ``1.1 − μ`` (≤ 1), σ = 1.5 low-res px (6 px at 640×480; the paper
  marks a disc of radius 4.5 px around each annotated location, §4.1).
* view-angle classes (:func:`label_classes`): the label's approach ``a = R[:, 0]`` binned to
  the nearest of V = 100 Fibonacci view points by ``−a`` and its in-plane angle to the
  nearest of A = 4 angles ``kπ/4`` (mod π), both exactly as GA-Grasp's
  :func:`simbench.learning.targets.bin_labels`; class ``c = v·A + a`` ∈ [0, V·A).
  V = 100, A = 4 are the paper's numbers (§4.2). The per-pixel multi-hot target (paper:
  multi-label classification, §2.2) is built at training time by :func:`multi_hot`: every
  class of the labels within ``VA_RADIUS`` = 1.5 low-res px of the pixel, valued by the
  best label score of that class there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simbench.learning.targets import bin_labels

__all__ = [
    "NUM_ANGLES",
    "NUM_VIEWS",
    "SCALE",
    "SIGMA_PX",
    "VA_RADIUS",
    "ViewTargets",
    "build_targets",
    "heatmap_target",
    "label_classes",
    "low_res_pixels",
    "multi_hot",
    "network_input",
    "visible_labels",
]

FloatArray = NDArray[np.float64]
NUM_VIEWS = 100   # seed 002 §4.2: V = 100 views
NUM_ANGLES = 4    # seed 002 §4.2: A = 4 in-plane angles
SCALE = 4         # 640×480 -> 160×120 (CPU budget; documented simplification)
SIGMA_PX = 1.5    # heatmap Gaussian, low-res px (paper: disc r = 4.5 px, §4.1)
VA_RADIUS = 1.5   # labels within this many low-res px give a pixel its classes
VISIBLE_TOL = 0.03  # m behind the first surface still reachable (search offsets ±2 cm + 1)


def network_input(rgb: NDArray[np.uint8], depth: NDArray[np.floating],
                  scale: int = SCALE) -> NDArray[np.float32]:
    """``(5, H/s, W/s)`` float32: RGB − 0.5, relative depth (dm), valid fraction (module doc)."""
    H, W = depth.shape
    if H % scale or W % scale:
        raise ValueError(f"image {W}x{H} is not divisible by the scale {scale}")
    h, w = H // scale, W // scale
    col = np.asarray(rgb, dtype=np.float32).reshape(h, scale, w, scale, 3).mean((1, 3)) / 255.0
    d = np.nan_to_num(np.asarray(depth, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    valid = d > 0
    blocks_v = valid.reshape(h, scale, w, scale)
    n = blocks_v.sum((1, 3))
    dsum = np.where(valid, d, 0.0).reshape(h, scale, w, scale).sum((1, 3))
    med = float(np.median(d[valid])) if valid.any() else 0.0
    dmean = np.where(n > 0, dsum / np.maximum(n, 1), med)
    rel = np.clip(np.where(n > 0, (dmean - med) / 0.1, 0.0), -3.0, 3.0)
    frac = n / float(scale * scale)
    out = np.concatenate([col.transpose(2, 0, 1) - 0.5, rel[None], frac[None]], axis=0)
    return out.astype(np.float32)


def visible_labels(rows: FloatArray, depth_clean: NDArray[np.floating], K: FloatArray,
                   tol: float = VISIBLE_TOL) -> NDArray[np.bool_]:
    """``(L,)`` True where the grasp point projects into the image and is at most ``tol``
    behind the clean first surface there (``t_z ≤ D(u, v) + tol``, ``D > 0``)."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 17)
    t = r[:, 13:16]
    H, W = depth_clean.shape
    ok = (t[:, 2] > 1e-6) & (r[:, 0] > 0)
    z = np.where(ok, t[:, 2], 1.0)
    u = np.rint(K[0, 0] * t[:, 0] / z + K[0, 2]).astype(np.int64)
    v = np.rint(K[1, 1] * t[:, 1] / z + K[1, 2]).astype(np.int64)
    ok &= (u >= 0) & (u < W) & (v >= 0) & (v < H)
    D = np.asarray(depth_clean, dtype=np.float64)[np.clip(v, 0, H - 1), np.clip(u, 0, W - 1)]
    return ok & (D > 0) & (t[:, 2] <= D + tol)


def low_res_pixels(t_cam: FloatArray, K: FloatArray, scale: int = SCALE) -> FloatArray:
    """``(L, 2)`` continuous low-res pixel coordinates ``(u, v)`` of camera points.

    Full-res pixel centre ``u`` maps to ``(u + 0.5)/s − 0.5`` (block centres are integers).
    """
    t = np.asarray(t_cam, dtype=np.float64).reshape(-1, 3)
    u = K[0, 0] * t[:, 0] / t[:, 2] + K[0, 2]
    v = K[1, 1] * t[:, 1] / t[:, 2] + K[1, 2]
    return np.stack([(u + 0.5) / scale - 0.5, (v + 0.5) / scale - 0.5], axis=1)


def heatmap_target(uv: FloatArray, scores: FloatArray, shape: tuple[int, int],
                   sigma: float = SIGMA_PX) -> NDArray[np.float32]:
    """``H(p) = max_l s_l exp(−‖p − p_l‖²/2σ²)`` on a ``shape`` = (h, w) grid (module doc).

    Evaluated in a ±3σ window around each label (the Gaussian is < 1.2 % beyond it).
    """
    h, w = shape
    out = np.zeros(h * w, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(uv) == 0:
        return out.reshape(h, w).astype(np.float32)
    r = int(np.ceil(3 * sigma))
    off = np.arange(-r, r + 1)
    du, dv = np.meshgrid(off, off)
    pu = np.rint(uv[:, 0]).astype(np.int64)[:, None] + du.reshape(1, -1)
    pv = np.rint(uv[:, 1]).astype(np.int64)[:, None] + dv.reshape(1, -1)
    inside = (pu >= 0) & (pu < w) & (pv >= 0) & (pv < h)
    d2 = (pu - uv[:, :1]) ** 2 + (pv - uv[:, 1:]) ** 2
    val = s[:, None] * np.exp(-d2 / (2 * sigma * sigma))
    np.maximum.at(out, (pv * w + pu)[inside], val[inside])
    return out.reshape(h, w).astype(np.float32)


def label_classes(rows: FloatArray, num_views: int = NUM_VIEWS,
                  num_angles: int = NUM_ANGLES) -> NDArray[np.int64]:
    """``(L,)`` view-angle class ``v·A + a`` of each row (score > 0 rows; binning of
    :func:`simbench.learning.targets.bin_labels`)."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 17)
    if np.any(r[:, 0] <= 0):
        raise ValueError("label_classes expects rows with score > 0 only")
    b = bin_labels(r, num_views, num_angles, 1)
    return (b.view.numpy() * num_angles + b.angle.numpy()).astype(np.int64)


def multi_hot(pixels: NDArray[np.integer], label_uv: FloatArray, label_cls: NDArray[np.integer],
              num_classes: int, radius: float = VA_RADIUS,
              label_score: FloatArray | None = None) -> NDArray[np.float32]:
    """``(P, C)`` per-pixel class targets from the labels within ``radius`` (low-res px).

    ``y_pc = max s_l`` over those labels ``l`` of class ``c`` (``s_l = 1`` without
    ``label_score``: a plain multi-hot), 0 for classes no nearby label has.
    """
    p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    out = np.zeros((len(p), num_classes), dtype=np.float32)
    if len(p) == 0 or len(label_uv) == 0:
        return out
    d2 = ((p[:, None, :] - np.asarray(label_uv)[None, :, :]) ** 2).sum(-1)
    i, j = np.nonzero(d2 <= radius * radius)
    s = np.ones(len(j), np.float32) if label_score is None else np.asarray(label_score, np.float32)[j]
    np.maximum.at(out, (i, np.asarray(label_cls, dtype=np.int64)[j]), s)
    return out


@dataclass
class ViewTargets:
    """One view's network input and targets (compact; multi-hot built per batch)."""

    x: NDArray[np.float32]          # (5, h, w) network input
    heat: NDArray[np.float32]       # (h, w) heatmap target in [0, 1]
    label_uv: NDArray[np.float32]   # (L, 2) low-res pixel of each visible label
    label_cls: NDArray[np.int16]    # (L,) view-angle class
    label_score: NDArray[np.float16]  # (L,) label score 1.1 − μ, clipped to ≤ 1


def build_targets(view: dict[str, NDArray[np.generic]], labels_cam: FloatArray,
                  scale: int = SCALE, num_views: int = NUM_VIEWS,
                  num_angles: int = NUM_ANGLES) -> ViewTargets:
    """Input + targets of a decoded view and its camera-frame labels (module docstring)."""
    K = np.asarray(view["K"], dtype=np.float64)
    depth = np.asarray(view["depth"])
    x = network_input(np.asarray(view["rgb"]), depth, scale)
    h, w = x.shape[1:]
    rows = np.asarray(labels_cam, dtype=np.float64).reshape(-1, 17)
    rows = rows[visible_labels(rows, np.asarray(view["depth_clean"]), K)]
    uv = low_res_pixels(rows[:, 13:16], K, scale)
    heat = heatmap_target(uv, np.minimum(rows[:, 0], 1.0), (h, w))
    cls = label_classes(rows, num_views, num_angles) if len(rows) else np.zeros(0, np.int64)
    return ViewTargets(x, heat, uv.astype(np.float32), cls.astype(np.int16),
                       np.minimum(rows[:, 0], 1.0).astype(np.float16))
