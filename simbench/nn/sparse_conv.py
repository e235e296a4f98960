"""Sparse 3D convolution in pure PyTorch (coordinate hashing + kernel maps).

Convention (shared with the dense references in ``tests/nn/test_sparse_conv.py``)
-------------------------------------------------------------------------------
A kernel of size ``k`` has per-axis offsets ``d in {-p, ..., k - 1 - p}`` with
``p = (k - 1) // 2`` (so ``{-1, 0, 1}`` for k = 3 and ``{0, 1}`` for k = 2).
The K = k³ offsets ``δ_k = (dx, dy, dz)`` are enumerated in C order, i.e.
``k = (jx * k + jy) * k + jz`` with ``δ = j - p``.  Weights are ``W`` of shape
(K, C_in, C_out).

* Convolution with stride ``s`` (``s = 1`` is *submanifold*: the output sites
  are the input sites; ``s > 1`` outputs ``unique(floor(c_i / s))``, per batch):

      y_o = b + Σ_k Σ_{i : c_i = s·c_o + dil·δ_k} x_i W_k

  This is exactly ``torch.nn.functional.conv3d(dense, w, stride=s,
  padding=p·dil, dilation=dil)`` evaluated at the output sites, with
  ``W_k = w[:, :, jx, jy, jz].T`` (cross-correlation, zeros at inactive sites).
  It matches MinkowskiEngine's rule "output o gathers inputs at o·s + offset",
  stated in grid units of the output tensor (see ``sparse_tensor``).

* Transposed convolution with stride ``s`` (upsampling onto given finer sites
  f) is the adjoint of the above:

      y_f = b + Σ_k Σ_{o : c_f = s·c_o + δ_k} x_o W_k

  i.e. ``conv_transpose3d(dense, w, stride=s, padding=p)`` at the sites f, with
  ``W_k = w[:, :, jx, jy, jz]`` (w of shape (C_in, C_out, k, k, k)).

Kernel maps
-----------
For each offset k the map lists the pairs (in_idx, out_idx) whose neighbour
exists.  Input keys are sorted once (``torch.sort``); because the hash is
linear in the coordinates, the K·M query keys are ``key(s·c_o) + key(δ_k)``
and one ``torch.searchsorted`` resolves them all.  Maps are cached in the
tensor's ``cache`` dict, which submanifold outputs share with their inputs,
so a network reuses one map per (resolution, kernel) level.

Compute: one gather of all P pair rows, one matmul per offset on its
contiguous segment, one ``index_add`` scatter of all messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from simbench.nn.sparse_tensor import (
    SparseTensor,
    coord_hash,
    coord_unhash,
    key_delta,
)


def kernel_offsets(kernel_size: int, dilation: int = 1) -> torch.Tensor:
    """(k³, 3) int64 offsets ``dil·(j - p)`` in C order, p = (k - 1) // 2."""
    if kernel_size < 1:
        raise ValueError("kernel_size must be >= 1")
    p = (kernel_size - 1) // 2
    r = torch.arange(kernel_size, dtype=torch.int64) - p
    g = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1).reshape(-1, 3)
    return g * dilation


@dataclass(frozen=True, eq=False)
class KernelMap:
    """Neighbour pairs of a convolution, grouped by kernel offset.

    ``in_idx[j]`` contributes to ``out_idx[j]`` through ``W[k]`` for the j in
    offset k's segment; segments are contiguous with sizes ``counts`` (K ints).
    """

    in_idx: torch.Tensor
    out_idx: torch.Tensor
    counts: list[int]
    num_in: int
    num_out: int

    @property
    def num_pairs(self) -> int:
        return int(self.in_idx.shape[0])


def _sorted_keys(in_keys: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.sort(in_keys)


def kernel_map(
    in_coords: torch.Tensor,
    out_coords: torch.Tensor,
    kernel_size: int,
    stride: int = 1,
    dilation: int = 1,
    in_keys: torch.Tensor | None = None,
) -> KernelMap:
    """Pairs (i, o, k) with ``c_i = stride·c_o + dilation·δ_k`` (same batch).

    Args:
        in_coords: (N, 4) ``[b, x, y, z]`` input sites (unique rows).
        out_coords: (M, 4) output sites, in grid units ``stride`` times coarser.
        in_keys: precomputed ``coord_hash(in_coords)`` (optional).
    """
    if in_keys is None:
        in_keys = coord_hash(in_coords)
    offs = kernel_offsets(kernel_size, dilation)
    K, N, M = offs.shape[0], int(in_keys.shape[0]), int(out_coords.shape[0])
    if N == 0 or M == 0:
        e = torch.zeros(0, dtype=torch.int64)
        return KernelMap(e, e, [0] * K, N, M)
    base_c = out_coords.clone()
    base_c[:, 1:] *= stride
    base = coord_hash(base_c)
    # Linear hash => neighbour key is a constant shift; coord_hash's margin
    # guarantees the shifted key never carries into another field.
    if int(offs.abs().max()) >= 64:
        raise ValueError("kernel extent too large for the hash margin")
    query = (key_delta(offs)[:, None] + base[None, :]).reshape(-1)  # (K*M,), k-major
    skeys, perm = _sorted_keys(in_keys)
    pos = torch.searchsorted(skeys, query).clamp_(max=N - 1)
    hit = skeys[pos] == query
    flat = hit.nonzero().squeeze(1)  # ascending => grouped by offset k
    in_idx = perm[pos[flat]]
    out_idx = flat % M
    counts = torch.bincount(flat // M, minlength=K).tolist()
    return KernelMap(in_idx, out_idx, counts, N, M)


def _apply(
    feats: torch.Tensor,
    weight: torch.Tensor,
    gather_idx: torch.Tensor,
    scatter_idx: torch.Tensor,
    counts: list[int],
    num_out: int,
) -> torch.Tensor:
    """out[scatter[j]] += feats[gather[j]] @ W[k(j)], segments by ``counts``."""
    gathered = feats.index_select(0, gather_idx)
    chunks = gathered.split(counts)
    msgs = [chunks[k] @ weight[k] for k in range(len(counts)) if counts[k] > 0]
    out = feats.new_zeros((num_out, weight.shape[2]))
    if not msgs:
        return out
    # Out-of-place index_add keeps autograd simple (grad wrt msgs is a gather).
    return out.index_add(0, scatter_idx, torch.cat(msgs))


def downsample_coords(x: SparseTensor, stride: int) -> tuple[torch.Tensor, dict]:
    """Coarse sites ``unique([b, floor(c / stride)])`` (sorted by key) and their cache.

    Cached in ``x.cache`` so every stride-``stride`` conv of ``x`` (and the
    matching transposed conv back onto ``x``) sees the *same* coords object.
    """
    hit = x.cache.get(("down", stride))
    if hit is not None:
        return hit
    c = x.coords.clone()
    c[:, 1:] = torch.div(c[:, 1:], stride, rounding_mode="floor")
    ukeys = torch.unique(coord_hash(c), sorted=True)
    coarse = coord_unhash(ukeys)
    cache: dict = {"keys": ukeys}
    x.cache[("down", stride)] = (coarse, cache)
    return coarse, cache


def _strided_map(
    fine: SparseTensor, coarse: torch.Tensor, k: int, s: int, dil: int
) -> KernelMap:
    """Map fine (input) -> coarse (output) sites, cached when ``coarse`` is fine's own."""
    cached = fine.cache.get(("down", s))
    key = ("down_map", k, s, dil)
    if cached is not None and cached[0] is coarse:
        km = fine.cache.get(key)
        if km is None:
            km = kernel_map(fine.coords, coarse, k, s, dil, in_keys=fine.keys())
            fine.cache[key] = km
        return km
    return kernel_map(fine.coords, coarse, k, s, dil, in_keys=fine.keys())


class _SparseConvBase(nn.Module):
    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int,
        stride: int,
        dilation: int,
        bias: bool,
    ) -> None:
        super().__init__()
        if stride < 1 or dilation < 1:
            raise ValueError("stride and dilation must be >= 1")
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.kernel_size = kernel_size
        self.stride = stride
        self.dilation = dilation
        K = kernel_size**3
        self.weight = nn.Parameter(torch.empty(K, in_channels, out_channels))
        self.bias = nn.Parameter(torch.empty(out_channels)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        # Same scale as torch's dense Conv3d default: U(-1/sqrt(fan_in), 1/sqrt(fan_in))
        # with fan_in = k³·C_in (kaiming_uniform with a = sqrt(5)).
        bound = 1.0 / math.sqrt(self.weight.shape[0] * self.in_channels)
        nn.init.uniform_(self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def extra_repr(self) -> str:
        return (
            f"{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, "
            f"stride={self.stride}, dilation={self.dilation}, bias={self.bias is not None}"
        )


class SparseConv3d(_SparseConvBase):
    """Sparse 3D convolution ``y_o = b + Σ_k Σ_{i: c_i = s·c_o + dil·δ_k} x_i W_k``.

    ``stride == 1``: submanifold (output sites = input sites, sparsity kept).
    ``stride > 1``: output sites ``unique(floor(c / stride))``, tensor stride ×stride.
    See the module docstring for the exact dense equivalent.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        stride: int = 1,
        dilation: int = 1,
        bias: bool = True,
    ) -> None:
        super().__init__(in_channels, out_channels, kernel_size, stride, dilation, bias)

    def forward(self, x: SparseTensor) -> SparseTensor:
        if x.num_channels != self.in_channels:
            raise ValueError(
                f"expected {self.in_channels} channels, got {x.num_channels}"
            )
        k, s, dil = self.kernel_size, self.stride, self.dilation
        if s == 1:
            key = ("sub_map", k, dil)
            km = x.cache.get(key)
            if km is None:
                km = kernel_map(x.coords, x.coords, k, 1, dil, in_keys=x.keys())
                x.cache[key] = km
            out_coords, out_cache, out_stride = x.coords, x.cache, x.stride
        else:
            out_coords, out_cache = downsample_coords(x, s)
            km = _strided_map(x, out_coords, k, s, dil)
            out_stride = x.stride * s
        y = _apply(x.feats, self.weight, km.in_idx, km.out_idx, km.counts, km.num_out)
        if self.bias is not None:
            y = y + self.bias
        return SparseTensor(out_coords, y, out_stride, out_cache)


class SparseConvTranspose3d(_SparseConvBase):
    """Transposed sparse conv onto given finer sites f:
    ``y_f = b + Σ_k Σ_{o: c_f = s·c_o + dil·δ_k} x_o W_k`` (adjoint of :class:`SparseConv3d`).

    ``forward(x, target)``: ``x`` at tensor stride ``target.stride * stride``;
    the output has ``target``'s sites, stride and cache (U-Net skip level).
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 2,
        stride: int = 2,
        dilation: int = 1,
        bias: bool = True,
    ) -> None:
        super().__init__(in_channels, out_channels, kernel_size, stride, dilation, bias)

    def forward(self, x: SparseTensor, target: SparseTensor) -> SparseTensor:
        if x.num_channels != self.in_channels:
            raise ValueError(
                f"expected {self.in_channels} channels, got {x.num_channels}"
            )
        if x.stride != target.stride * self.stride:
            raise ValueError(
                f"input tensor stride {x.stride} != target stride {target.stride} × {self.stride}"
            )
        km = _strided_map(
            target, x.coords, self.kernel_size, self.stride, self.dilation
        )
        # Same pairs as the strided conv fine -> coarse, read backwards.
        y = _apply(x.feats, self.weight, km.out_idx, km.in_idx, km.counts, km.num_in)
        if self.bias is not None:
            y = y + self.bias
        return SparseTensor(target.coords, y, target.stride, target.cache)


class SparseLinear(nn.Module):
    """1×1×1 convolution: a per-voxel ``nn.Linear`` on the features."""

    def __init__(self, in_channels: int, out_channels: int, bias: bool = True) -> None:
        super().__init__()
        self.linear = nn.Linear(in_channels, out_channels, bias=bias)

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace_feats(self.linear(x.feats))


class SparseBatchNorm(nn.Module):
    """``BatchNorm1d`` over all active voxels of the batch (statistics per channel)."""

    def __init__(
        self, num_features: int, eps: float = 1e-5, momentum: float = 0.1
    ) -> None:
        super().__init__()
        self.bn = nn.BatchNorm1d(num_features, eps=eps, momentum=momentum)

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace_feats(self.bn(x.feats))


class SparseReLU(nn.Module):
    """ReLU on the features (inactive sites stay implicit zeros)."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace_feats(torch.relu(x.feats))
