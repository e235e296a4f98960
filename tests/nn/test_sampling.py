"""Farthest point sampling: distinct indices, better spread than random, repeats when short."""

from __future__ import annotations

import torch

from simbench.nn.sampling import farthest_point_sampling


def test_fps_distinct_and_spread() -> None:
    g = torch.Generator().manual_seed(0)
    pts = torch.rand(2000, 3, generator=g)
    idx = farthest_point_sampling(pts, 64)
    assert len(torch.unique(idx)) == 64

    def min_pd(i: torch.Tensor) -> float:
        d = torch.cdist(pts[i], pts[i])
        d.fill_diagonal_(float("inf"))
        return float(d.min())

    rand = sum(min_pd(torch.randperm(2000, generator=g)[:64]) for _ in range(20)) / 20
    assert min_pd(idx) > rand
    few = farthest_point_sampling(pts[:10], 64)
    assert few.shape == (64,) and len(torch.unique(few)) == 10


def test_fps_follows_its_definition_step_by_step() -> None:
    """Each pick is the point farthest from those picked so far (float32 distances, first of ties)."""
    pts = torch.rand(500, 3, generator=torch.Generator().manual_seed(1))
    idx = farthest_point_sampling(pts, 40, start=7).tolist()
    assert idx[0] == 7
    dist = torch.full((500,), float("inf"))
    for t in range(1, 40):
        dist = torch.minimum(dist, ((pts - pts[idx[t - 1]]) ** 2).sum(dim=1))
        assert idx[t] == int(torch.argmax(dist))
