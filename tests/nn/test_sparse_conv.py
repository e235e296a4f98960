"""Sparse conv (simbench.nn) vs dense torch conv3d on small random grids.

Dense references use the convention documented in ``simbench.nn.sparse_conv``:
offsets δ = j - p with p = (k - 1) // 2, i.e. dense padding p.
"""

from __future__ import annotations

import time

import pytest
import torch
import torch.nn.functional as F

from simbench.nn import (
    SparseBatchNorm,
    SparseConv3d,
    SparseConvTranspose3d,
    SparseLinear,
    SparseReLU,
    SparseTensor,
    kernel_map,
    voxelize,
)

G = 8  # grid edge
B = 2  # batch


def random_sparse(
    gen: torch.Generator,
    c: int,
    dtype: torch.dtype,
    occupancy: float = 0.15,
    grid: int = G,
) -> SparseTensor:
    mask = torch.rand((B, grid, grid, grid), generator=gen) < occupancy
    coords = mask.nonzero().to(torch.int64)
    # shuffle rows: nothing may rely on input order
    coords = coords[torch.randperm(len(coords), generator=gen)]
    feats = torch.randn((len(coords), c), generator=gen, dtype=dtype)
    return SparseTensor(coords, feats)


def dense_at(dense: torch.Tensor, coords: torch.Tensor) -> torch.Tensor:
    """(B, C, X, Y, Z) sampled at coords -> (N, C)."""
    b, x, y, z = coords.unbind(1)
    return dense.permute(0, 2, 3, 4, 1)[b, x, y, z]


def to_dense_weight(conv: SparseConv3d) -> torch.Tensor:
    """(K, Cin, Cout) -> conv3d weight (Cout, Cin, k, k, k)."""
    k = conv.kernel_size
    return conv.weight.reshape(k, k, k, conv.in_channels, conv.out_channels).permute(
        4, 3, 0, 1, 2
    )


def to_dense_weight_t(conv: SparseConvTranspose3d) -> torch.Tensor:
    """(K, Cin, Cout) -> conv_transpose3d weight (Cin, Cout, k, k, k)."""
    k = conv.kernel_size
    return conv.weight.reshape(k, k, k, conv.in_channels, conv.out_channels).permute(
        3, 4, 0, 1, 2
    )


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 1e-5)])
@pytest.mark.parametrize("kernel_size", [3, 1, 5])
def test_submanifold_matches_dense(
    dtype: torch.dtype, tol: float, kernel_size: int
) -> None:
    gen = torch.Generator().manual_seed(0)
    for trial in range(3):
        x = random_sparse(gen, 5, dtype)
        conv = SparseConv3d(5, 7, kernel_size=kernel_size).to(dtype)
        y = conv(x)
        assert y.coords is x.coords and y.stride == 1
        p = (kernel_size - 1) // 2
        ref = F.conv3d(
            x.to_dense(B, (G,) * 3), to_dense_weight(conv), conv.bias, padding=p
        )
        diff = (y.feats - dense_at(ref, x.coords)).abs().max().item()
        print(f"submanifold k={kernel_size} {dtype} max|diff|={diff:.3g}")
        assert diff < tol


def test_dilated_submanifold_matches_dense() -> None:
    gen = torch.Generator().manual_seed(5)
    x = random_sparse(gen, 3, torch.float64, occupancy=0.3)
    conv = SparseConv3d(3, 4, kernel_size=3, dilation=2).double()
    ref = F.conv3d(
        x.to_dense(B, (G,) * 3), to_dense_weight(conv), conv.bias, padding=2, dilation=2
    )
    assert (conv(x).feats - dense_at(ref, x.coords)).abs().max().item() < 1e-10


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 1e-5)])
@pytest.mark.parametrize("kernel_size", [3, 2])
def test_strided_matches_dense(
    dtype: torch.dtype, tol: float, kernel_size: int
) -> None:
    gen = torch.Generator().manual_seed(1)
    for trial in range(3):
        x = random_sparse(gen, 4, dtype)
        conv = SparseConv3d(4, 6, kernel_size=kernel_size, stride=2).to(dtype)
        y = conv(x)
        assert y.stride == 2
        # output sites are exactly unique(floor(c / 2))
        expect = torch.unique(
            torch.cat(
                [x.coords[:, :1], torch.div(x.coords[:, 1:], 2, rounding_mode="floor")],
                1,
            ),
            dim=0,
        )
        got = torch.unique(y.coords, dim=0)
        assert torch.equal(expect, got)
        p = (kernel_size - 1) // 2
        ref = F.conv3d(
            x.to_dense(B, (G,) * 3),
            to_dense_weight(conv),
            conv.bias,
            stride=2,
            padding=p,
        )
        diff = (y.feats - dense_at(ref, y.coords)).abs().max().item()
        print(f"strided k={kernel_size} {dtype} max|diff|={diff:.3g}")
        assert diff < tol


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 1e-5)])
@pytest.mark.parametrize("kernel_size", [2, 3])
def test_transpose_matches_dense(
    dtype: torch.dtype, tol: float, kernel_size: int
) -> None:
    gen = torch.Generator().manual_seed(2)
    for trial in range(3):
        fine = random_sparse(gen, 3, dtype)
        down = SparseConv3d(3, 4, kernel_size=2, stride=2).to(dtype)
        coarse = down(fine)
        up = SparseConvTranspose3d(4, 5, kernel_size=kernel_size, stride=2).to(dtype)
        y = up(coarse, fine)
        assert y.coords is fine.coords and y.stride == 1
        p = (kernel_size - 1) // 2
        n = G // 2
        out_pad = G - ((n - 1) * 2 - 2 * p + kernel_size)
        ref = F.conv_transpose3d(
            coarse.to_dense(B, (n,) * 3),
            to_dense_weight_t(up),
            up.bias,
            stride=2,
            padding=p,
            output_padding=out_pad,
        )
        assert ref.shape[-3:] == (G, G, G)
        diff = (y.feats - dense_at(ref, fine.coords)).abs().max().item()
        print(f"transpose k={kernel_size} {dtype} max|diff|={diff:.3g}")
        assert diff < tol
        # uncached path (coarse coords not derived from fine) gives the same result
        other = SparseTensor(coarse.coords.clone(), coarse.feats, coarse.stride)
        assert (up(other, fine).feats - y.feats).abs().max().item() == 0.0


@pytest.mark.parametrize("stride", [1, 2])
def test_gradients_match_dense(stride: int) -> None:
    gen = torch.Generator().manual_seed(3)
    x = random_sparse(gen, 4, torch.float64)
    feats = x.feats.clone().requires_grad_(True)
    xs = x.replace_feats(feats)
    conv = SparseConv3d(4, 3, kernel_size=3, stride=stride).double()
    y = conv(xs)
    g_out = torch.randn(y.feats.shape, generator=gen, dtype=torch.float64)
    (y.feats * g_out).sum().backward()

    w_dense = to_dense_weight(conv).detach().clone().requires_grad_(True)
    b_dense = conv.bias.detach().clone().requires_grad_(True)
    d_in = x.to_dense(B, (G,) * 3).requires_grad_(True)
    ref = F.conv3d(d_in, w_dense, b_dense, stride=stride, padding=1)
    (dense_at(ref, y.coords) * g_out).sum().backward()

    k = 3
    gw_dense = w_dense.grad.permute(2, 3, 4, 1, 0).reshape(k**3, 4, 3)
    dw = (conv.weight.grad - gw_dense).abs().max().item()
    db = (conv.bias.grad - b_dense.grad).abs().max().item()
    dx = (feats.grad - dense_at(d_in.grad, x.coords)).abs().max().item()
    print(f"grad stride={stride} max|dW|={dw:.3g} |db|={db:.3g} |dx|={dx:.3g}")
    assert max(dw, db, dx) < 1e-5


def test_kernel_map_cached_and_shared() -> None:
    gen = torch.Generator().manual_seed(4)
    x = random_sparse(gen, 2, torch.float32)
    c1, c2 = SparseConv3d(2, 2), SparseConv3d(2, 2)
    y = c1(x)
    n = len(x.cache)
    c2(y)  # same coords => same cache, no new entries
    assert y.cache is x.cache and len(x.cache) == n
    d1, d2 = SparseConv3d(2, 2, 2, stride=2), SparseConv3d(2, 2, 2, stride=2)
    assert d1(x).coords is d2(x).coords
    # map content: centre offset of a submanifold map is the identity
    km = kernel_map(x.coords, x.coords, 3)
    lo, hi = sum(km.counts[:13]), sum(km.counts[:14])
    assert torch.equal(km.in_idx[lo:hi], km.out_idx[lo:hi])
    assert km.counts[13] == len(x)


def test_wrappers_and_empty() -> None:
    gen = torch.Generator().manual_seed(6)
    x = random_sparse(gen, 4, torch.float32)
    y = SparseReLU()(SparseBatchNorm(4)(SparseLinear(4, 4)(x)))
    assert y.coords is x.coords and (y.feats >= 0).all()
    e = SparseTensor(torch.zeros((0, 4), dtype=torch.int64), torch.zeros((0, 3)))
    assert SparseConv3d(3, 5)(e).feats.shape == (0, 5)
    assert SparseConv3d(3, 5, stride=2)(e).feats.shape == (0, 5)


def test_voxelize_averages() -> None:
    vs = 0.005
    pts = torch.tensor(
        [
            [0.0011, 0.0012, 0.0013],
            [0.0041, 0.0032, 0.0001],
            [0.0061, 0.0, 0.0],
            [-0.0001, 0.0, 0.0],
        ],
        dtype=torch.float64,
    )
    f = torch.tensor(
        [[1.0, 2.0], [3.0, 6.0], [5.0, 5.0], [7.0, 7.0]], dtype=torch.float64
    )
    # list form: batch 0 = all four points, batch 1 = first point again
    st, inv = voxelize([pts, pts[:1]], [f, f[:1] * 10], vs)
    rows = {tuple(c): st.feats[i].tolist() for i, c in enumerate(st.coords.tolist())}
    assert rows == {
        (0, 0, 0, 0): [2.0, 4.0],  # mean of points 0 and 1
        (0, 1, 0, 0): [5.0, 5.0],
        (0, -1, 0, 0): [7.0, 7.0],  # floor, not truncation
        (1, 0, 0, 0): [10.0, 20.0],
    }
    assert inv.shape == (5,)
    assert torch.equal(
        st.coords[inv][:, 1:], torch.floor(torch.cat([pts, pts[:1]]) / vs).long()
    )
    # tensor + batch-id form gives the same voxels
    st2, inv2 = voxelize(
        torch.cat([pts, pts[:1]]),
        torch.cat([f, f[:1] * 10]),
        vs,
        batch=torch.tensor([0, 0, 0, 0, 1]),
    )
    assert torch.equal(st2.coords, st.coords) and torch.equal(st2.feats, st.feats)
    assert torch.equal(inv2, inv)


def tabletop_cloud(n: int, gen: torch.Generator) -> torch.Tensor:
    """~n points: a 0.4 m table plane plus the surfaces of a few boxes/spheres on it."""
    n_table = n // 2
    table = torch.cat(
        [torch.rand(n_table, 2, generator=gen) * 0.4, torch.zeros(n_table, 1)], 1
    )
    objs = []
    per = (n - n_table) // 4
    for i in range(4):
        d = torch.randn(per, 3, generator=gen)
        d = d / d.norm(dim=1, keepdim=True)
        r = 0.03 + 0.02 * i
        centre = torch.tensor([0.08 + 0.08 * i, 0.1 + 0.05 * i, r])
        if i % 2:  # box surface: project direction onto the cube
            d = d / d.abs().max(dim=1, keepdim=True).values
        objs.append(centre + r * d)
    return torch.cat([table] + objs)


def benchmark(
    n_points: int = 20000, channels: int = 32, repeats: int = 10
) -> dict[str, float]:
    """Time a C→C kernel-3 submanifold conv on a 20k-point table-top cloud at 5 mm."""
    gen = torch.Generator().manual_seed(0)
    pts = tabletop_cloud(n_points, gen)
    feats = torch.randn(len(pts), channels, generator=gen)
    t0 = time.perf_counter()
    x, _ = voxelize(pts, feats, 0.005)
    t_vox = time.perf_counter() - t0
    conv = SparseConv3d(channels, channels, 3)
    t0 = time.perf_counter()
    km = kernel_map(x.coords, x.coords, 3, in_keys=x.keys())
    t_map = time.perf_counter() - t0
    with torch.no_grad():
        conv(x)  # warm-up, builds and caches the map
        t0 = time.perf_counter()
        for _ in range(repeats):
            conv(x)
        t_fwd = (time.perf_counter() - t0) / repeats
    xg = x.replace_feats(x.feats.clone().requires_grad_(True))
    t0 = time.perf_counter()
    conv(xg).feats.sum().backward()
    t_fb = time.perf_counter() - t0
    res = {
        "points": float(len(pts)),
        "voxels": float(len(x)),
        "pairs": float(km.num_pairs),
        "voxelize_ms": 1e3 * t_vox,
        "kernel_map_ms": 1e3 * t_map,
        "forward_ms": 1e3 * t_fwd,
        "forward_backward_ms": 1e3 * t_fb,
        "threads": float(torch.get_num_threads()),
    }
    return res


def test_benchmark_prints() -> None:
    """Reports timings (run with -s); never asserts on time."""
    res = benchmark(repeats=3)
    print("sparse conv benchmark:", {k: round(v, 2) for k, v in res.items()})
    assert res["voxels"] > 0


if __name__ == "__main__":
    print({k: round(v, 2) for k, v in benchmark().items()})
