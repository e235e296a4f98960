"""Farthest point sampling (pure torch), used to pick well-spread seed points of a cloud."""

from __future__ import annotations

import torch

__all__ = ["farthest_point_sampling"]


def farthest_point_sampling(xyz: torch.Tensor, m: int, start: int = 0) -> torch.Tensor:
    """Farthest point sampling of ``m`` indices from ``xyz`` (n, 3).

    Greedy: ``i_0 = start``, ``d_j = ‖p_j − p_{i_0}‖²``, then for t = 1..m−1
    ``i_t = argmax_j d_j`` and ``d_j ← min(d_j, ‖p_j − p_{i_t}‖²)``; each step is
    one vectorised O(n) update.  If ``n < m`` the n indices (all points, in FPS
    order) are repeated cyclically.  Returns (m,) int64.
    """
    n = int(xyz.shape[0])
    if n == 0:
        raise ValueError("FPS needs at least one point")
    k = min(m, n)
    pts = xyz.detach()
    idx = torch.empty(k, dtype=torch.int64, device=xyz.device)
    dist = torch.full((n,), float("inf"), dtype=pts.dtype, device=xyz.device)
    cur = int(start) % n
    for t in range(k):
        idx[t] = cur
        d = ((pts - pts[cur]) ** 2).sum(dim=1)
        dist = torch.minimum(dist, d)
        cur = int(torch.argmax(dist))
    if k < m:
        idx = idx[torch.arange(m, device=xyz.device) % k]
    return idx
