"""LocNet / ViewAngleNet input and training targets from one dataset view (Chu et al. §2, §4.1).

Pure numpy functions of a decoded view (``simbench.dataset.storage.read_view``) and its
camera-frame label rows (``view_labels``); no file access, no MuJoCo.

Input (:func:`network_input`)
-----------------------------
The 640×480 frame is reduced by ``SCALE`` = 8 to 80×60 (a CPU-sized choice: one cell is
≈ 6.5 mm at the wrist camera's ~0.5 m, below the labels' 15 mm grasp-point grid and the 3 cm
grasp NMS; the paper feeds full RealSense frames to a ResNet-50 FPN). Per s×s block: mean
RGB/255 − 0.5; mean of
the valid (> 0) **noisy** depth, written relative to the frame's median valid depth in
decimetres ``(d − median)/0.1`` clipped to ±3 (0 where the block has no valid pixel); the
valid fraction.
Camera-frame normals of the block-mean depth (:func:`block_normals`; 3 channels, derived from
the depth so still "RGB-D" input, added because the approach directions of the labels follow
the surface normal). So 8 channels, ``(8, H/s, W/s)`` float32.

Targets
-------
Labels: GraspNet rows ``[score, width, height, depth, R(9), t(3), id]``, ``t`` the grasp
point. Only **visible** grasp points are kept (:func:`visible_labels`): ``t`` projects
inside the image and lies at most ``tol`` = 3 cm behind the clean first-surface depth there
(the search of :mod:`simbench.detectors.locnet.search` moves the gripper point ±2 cm along the ray, so
points deeper than that cannot be reached from the pixel).

* heatmap (:func:`heatmap_target`): at low-res pixel ``p``,
  ``H(p) = max_l s_l · exp(−‖p − p_l‖² / 2σ²)``, ``p_l`` the label's projected centre,
  ``s_l`` its score ``1.1 − μ`` (≤ 1), σ = 1 low-res px (8 px at 640×480; the paper
  marks a disc of radius 4.5 px around each annotated location, §4.1).
* view-angle classes (:func:`label_classes`): the label's approach ``a = R[:, 0]`` binned to
  the nearest of V = 100 Fibonacci view points by ``−a`` and its in-plane angle to the
  nearest of A = 4 angles ``kπ/4`` (mod π), both exactly as GA-Grasp's
  :func:`simbench.detectors.ga_grasp.targets.bin_labels`; class ``c = v·A + a`` ∈ [0, V·A).
  V = 100, A = 4 are the paper's numbers (§4.2). The per-pixel multi-hot target (paper:
  multi-label classification, §2.2) is built at training time by :func:`multi_hot`: every
  class of the labels within ``VA_RADIUS`` = 1 low-res px of the pixel, valued by the
  best label score of that class there. In training the target is smoothed over nearby
  rotations, ``y' = y·K`` with :func:`class_kernel` (σ = 15°), so a neighbouring bin of a
  labelled rotation (views are ~20° apart) is not scored as a plain miss.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from simbench.nn.grasp_bins import bin_labels, fibonacci_views, viewpoint_to_matrix

__all__ = [
    "NUM_ANGLES",
    "NUM_VIEWS",
    "SCALE",
    "SIGMA_PX",
    "VA_RADIUS",
    "ViewTargets",
    "block_normals",
    "build_targets",
    "class_angles",
    "class_kernel",
    "class_rotations",
    "heatmap_target",
    "label_classes",
    "low_res_pixels",
    "multi_hot",
    "network_input",
    "visible_labels",
]

FloatArray = NDArray[np.float64]
NUM_VIEWS = 100   # Chu et al. §4.2: V = 100 views
NUM_ANGLES = 4    # Chu et al. §4.2: A = 4 in-plane angles
SCALE = 8         # 640×480 -> 80×60 (CPU budget; documented simplification)
SIGMA_PX = 1.0    # heatmap Gaussian, low-res px (paper: disc r = 4.5 px, §4.1)
VA_RADIUS = 1.0   # labels within this many low-res px give a pixel its classes
KERNEL_SIGMA_DEG = 15.0  # view-angle target smoothing (half GraspNet's 30° NMS angle)
VISIBLE_TOL = 0.03  # m behind the first surface still reachable (search offsets ±2 cm + 1)


def block_normals(d: NDArray[np.floating], K: FloatArray, scale: int,
                  max_jump: float = 0.02) -> NDArray[np.float32]:
    """``(3, h, w)`` camera-frame unit normals of the block-mean depth ``d`` (0 = none).

    Block centres back-project to ``X = d·K⁻¹[(u+½)s−½, (v+½)s−½, 1]ᵀ``; the normal is
    ``(X(u+1) − X(u−1)) × (X(v+1) − X(v−1))`` normalised and turned toward the camera
    (``n·X < 0``), undefined (0) at the border and where a neighbour is invalid or more
    than ``max_jump`` m away in depth (the stencil of ``sensing.pointcloud``, on blocks).
    """
    h, w = d.shape
    uc = (np.arange(w) + 0.5) * scale - 0.5
    vc = (np.arange(h) + 0.5) * scale - 0.5
    X = np.stack([(uc[None, :] - K[0, 2]) * d / K[0, 0], (vc[:, None] - K[1, 2]) * d / K[1, 1], d], -1)
    n = np.zeros((h, w, 3))
    du = X[1:-1, 2:] - X[1:-1, :-2]
    dv = X[2:, 1:-1] - X[:-2, 1:-1]
    c = np.cross(du, dv)
    nb = np.stack([d[1:-1, 2:], d[1:-1, :-2], d[2:, 1:-1], d[:-2, 1:-1]])
    ok = (d[1:-1, 1:-1] > 0) & np.all(nb > 0, 0) & np.all(np.abs(nb - d[1:-1, 1:-1]) <= max_jump, 0)
    norm = np.linalg.norm(c, axis=-1)
    ok &= norm > 1e-12
    c = np.where(ok[..., None], c / np.where(norm > 0, norm, 1.0)[..., None], 0.0)
    c = np.where((np.einsum("hwi,hwi->hw", c, X[1:-1, 1:-1]) > 0)[..., None], -c, c)
    n[1:-1, 1:-1] = c
    return n.transpose(2, 0, 1).astype(np.float32)


def network_input(rgb: NDArray[np.uint8], depth: NDArray[np.floating], K: FloatArray,
                  scale: int = SCALE) -> NDArray[np.float32]:
    """``(8, H/s, W/s)`` float32: RGB − 0.5, relative depth (dm), valid fraction, block
    normals (:func:`block_normals`) (module doc)."""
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
    dmean = np.where(n > 0, dsum / np.maximum(n, 1), 0.0)
    rel = np.clip(np.where(n > 0, (dmean - med) / 0.1, 0.0), -3.0, 3.0)
    frac = n / float(scale * scale)
    nrm = block_normals(dmean, np.asarray(K, dtype=np.float64), scale)
    out = np.concatenate([col.transpose(2, 0, 1) - 0.5, rel[None], frac[None], nrm], axis=0)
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
    :func:`simbench.detectors.ga_grasp.targets.bin_labels`)."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 17)
    if np.any(r[:, 0] <= 0):
        raise ValueError("label_classes expects rows with score > 0 only")
    b = bin_labels(r, num_views, num_angles, 1)
    return (b.view.numpy() * num_angles + b.angle.numpy()).astype(np.int64)


def class_rotations(classes: NDArray[np.integer], num_views: int = NUM_VIEWS,
                    num_angles: int = NUM_ANGLES) -> FloatArray:
    """Camera-frame rotations ``(N, 3, 3)`` of classes ``c = v·A + a`` (inverse of the binning):
    approach ``−u_v`` (``u_v`` the v-th Fibonacci view point), in-plane angle ``a·π/A``."""
    c = torch.as_tensor(np.asarray(classes, dtype=np.int64))
    views = fibonacci_views(num_views, dtype=torch.float64)
    a = -views[torch.div(c, num_angles, rounding_mode="floor")]
    theta = (c % num_angles).to(torch.float64) * (np.pi / num_angles)
    return viewpoint_to_matrix(a, theta).numpy()


@functools.lru_cache(maxsize=4)
def class_angles(num_views: int = NUM_VIEWS, num_angles: int = NUM_ANGLES) -> FloatArray:
    """``(C, C)`` finger-swap-symmetric geodesic angles between the classes' rotations.

    ``φ = acos((tr(RaᵀRb) − 1)/2)``, the smaller of it for ``Rb`` and ``Rb·diag(1, −1, −1)``
    (as :func:`simbench.geometry.antipodal.rotation_angle`), with the traces as one
    matrix product of the flattened rotations. Cached (read-only result).
    """
    R = class_rotations(np.arange(num_views * num_angles), num_views, num_angles).reshape(-1, 9)
    flip = np.tile([1.0, -1.0, -1.0], 3)             # Rb·diag(1, −1, −1) flips columns 1, 2
    tr = np.maximum(R @ R.T, R @ (R * flip).T)
    phi = np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))
    phi.flags.writeable = False
    return phi


def class_kernel(num_views: int = NUM_VIEWS, num_angles: int = NUM_ANGLES,
                 sigma_deg: float = KERNEL_SIGMA_DEG) -> NDArray[np.float32]:
    """``(C, C)`` ``k_cc' = exp(−φ²/2σ²)``, φ from :func:`class_angles`."""
    phi = class_angles(num_views, num_angles)
    return np.exp(-phi**2 / (2 * np.deg2rad(sigma_deg) ** 2)).astype(np.float32)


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

    x: NDArray[np.float32]          # (8, h, w) network input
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
    x = network_input(np.asarray(view["rgb"]), depth, K, scale)
    h, w = x.shape[1:]
    rows = np.asarray(labels_cam, dtype=np.float64).reshape(-1, 17)
    rows = rows[visible_labels(rows, np.asarray(view["depth_clean"]), K)]
    uv = low_res_pixels(rows[:, 13:16], K, scale)
    heat = heatmap_target(uv, np.minimum(rows[:, 0], 1.0), (h, w))
    cls = label_classes(rows, num_views, num_angles) if len(rows) else np.zeros(0, np.int64)
    return ViewTargets(x, heat, uv.astype(np.float32), cls.astype(np.int16),
                       np.minimum(rows[:, 0], 1.0).astype(np.float16))
