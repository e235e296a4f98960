"""Sparse voxel tensor and point-cloud voxelisation in pure PyTorch.

A :class:`SparseTensor` stores only the active voxels of a batch of 3D grids:
``coords`` (N, 4) int64 rows ``[b, x, y, z]`` and ``feats`` (N, C).  Coordinates
are integer voxel indices *at the tensor's own resolution*: a tensor with
``stride = s`` lives on a grid whose cells are ``s`` input voxels wide, so its
voxel ``c`` covers world points ``[c * s * voxel_size, (c + 1) * s * voxel_size)``.
(MinkowskiEngine instead keeps coordinates in input-voxel units, multiples of
``s``; the two conventions differ only by that factor ``s``.)

Hashing: every coordinate row is packed into one int64 key (see
:func:`coord_hash`).  The packing is *linear* in x, y and z, so the key of a
neighbour ``c + d`` is ``key(c) + key_delta(d)``; kernel maps exploit this to
look up all neighbours of all voxels with one ``searchsorted``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch

# Bit layout of the 64-bit key: 9 bits batch | 18 bits x | 18 bits y | 18 bits z
# (63 bits, so keys stay non-negative in a signed int64).  Spatial coordinates
# are shifted by COORD_OFFSET into [0, 2**18).  With 5 mm voxels that is a
# +-655 m range, far more than any table-top scene; 512 batch entries.
COORD_BITS = 18
BATCH_BITS = 63 - 3 * COORD_BITS
COORD_OFFSET = 1 << (COORD_BITS - 1)
# Keep a margin so that neighbour queries c + d (|d| <= MARGIN) never carry
# across a bit field and alias a different voxel.
COORD_MARGIN = 64
_R = 1 << COORD_BITS


def coord_hash(coords: torch.Tensor) -> torch.Tensor:
    """Pack (N, 4) ``[b, x, y, z]`` int64 rows into (N,) int64 keys.

    key = ((b * R + x + o) * R + y + o) * R + z + o, with R = 2**18, o = 2**17.
    Distinct in-range rows map to distinct keys and the key order is
    lexicographic in (b, x, y, z).  Raises if a coordinate is out of range.
    """
    if coords.ndim != 2 or coords.shape[1] != 4:
        raise ValueError(f"coords must be (N, 4), got {tuple(coords.shape)}")
    c = coords.to(torch.int64)
    if c.numel():
        xyz = c[:, 1:]
        lim = COORD_OFFSET - COORD_MARGIN
        if int(xyz.min()) < -lim or int(xyz.max()) >= lim:
            raise ValueError(f"voxel coordinates must lie in [-{lim}, {lim})")
        b = c[:, 0]
        if int(b.min()) < 0 or int(b.max()) >= (1 << BATCH_BITS):
            raise ValueError(f"batch index must lie in [0, {1 << BATCH_BITS})")
    return (
        (c[:, 0] * _R + (c[:, 1] + COORD_OFFSET)) * _R + (c[:, 2] + COORD_OFFSET)
    ) * _R + (c[:, 3] + COORD_OFFSET)


def key_delta(offsets: torch.Tensor) -> torch.Tensor:
    """Key increment of spatial offsets (K, 3): key(c + d) = key(c) + key_delta(d)."""
    d = offsets.to(torch.int64)
    return (d[:, 0] * _R + d[:, 1]) * _R + d[:, 2]


def coord_unhash(keys: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`coord_hash`: (N,) keys -> (N, 4) ``[b, x, y, z]``."""
    mask = _R - 1
    z = (keys & mask) - COORD_OFFSET
    y = ((keys >> COORD_BITS) & mask) - COORD_OFFSET
    x = ((keys >> (2 * COORD_BITS)) & mask) - COORD_OFFSET
    b = keys >> (3 * COORD_BITS)
    return torch.stack([b, x, y, z], dim=1)


@dataclass(frozen=True, eq=False)
class SparseTensor:
    """Active voxels of a batch of 3D feature grids.

    Attributes:
        coords: (N, 4) int64 ``[b, x, y, z]`` voxel indices at this tensor's
            resolution; rows are unique.
        feats: (N, C) float features, row i belongs to ``coords[i]``.
        stride: tensor stride relative to the input grid (1 at the input, 2
            after one stride-2 convolution, ...).
        cache: kernel maps and downsampled coordinates computed for these
            coordinates.  Shared (same dict object) by every tensor that has the
            same ``coords`` object, e.g. the outputs of submanifold
            convolutions, so a U-Net builds each kernel map once per level.
    """

    coords: torch.Tensor
    feats: torch.Tensor
    stride: int = 1
    cache: dict[Any, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.coords.ndim != 2 or self.coords.shape[1] != 4:
            raise ValueError(f"coords must be (N, 4), got {tuple(self.coords.shape)}")
        if self.coords.dtype != torch.int64:
            raise TypeError("coords must be int64")
        if self.feats.ndim != 2 or self.feats.shape[0] != self.coords.shape[0]:
            raise ValueError(
                f"feats must be (N, C) with N={self.coords.shape[0]}, got {tuple(self.feats.shape)}"
            )

    @property
    def num_channels(self) -> int:
        return int(self.feats.shape[1])

    def __len__(self) -> int:
        return int(self.coords.shape[0])

    def replace_feats(self, feats: torch.Tensor) -> SparseTensor:
        """Same sites (and shared cache), new features."""
        return SparseTensor(self.coords, feats, self.stride, self.cache)

    def keys(self) -> torch.Tensor:
        """Hash keys of ``coords`` (cached)."""
        k = self.cache.get("keys")
        if k is None:
            k = coord_hash(self.coords)
            self.cache["keys"] = k
        return k

    def to_dense(self, batch_size: int, spatial_shape: Sequence[int]) -> torch.Tensor:
        """Dense (B, C, X, Y, Z) tensor with zeros at inactive sites (for tests).

        Coordinates must lie in ``[0, spatial_shape)``.
        """
        X, Y, Z = (int(s) for s in spatial_shape)
        dense = self.feats.new_zeros((batch_size, X, Y, Z, self.num_channels))
        b, x, y, z = self.coords.unbind(1)
        dense = dense.index_put((b, x, y, z), self.feats)
        return dense.permute(0, 4, 1, 2, 3).contiguous()


def voxelize(
    points: torch.Tensor | Sequence[torch.Tensor],
    feats: torch.Tensor | Sequence[torch.Tensor],
    voxel_size: float,
    batch: torch.Tensor | None = None,
) -> tuple[SparseTensor, torch.Tensor]:
    """Quantise points to voxels, averaging the features of points that share one.

    Args:
        points: either a list of B (Ni, 3) float tensors (batch id = list index)
            or one (N, 3) tensor with ``batch`` (N,) int ids (0 if omitted).
        feats: matching list of (Ni, C) tensors or one (N, C) tensor (e.g.
            RGB ⊕ normal ⊕ xyz).
        voxel_size: edge length in the units of ``points`` (e.g. 0.005 m).

    Returns:
        ``(tensor, inverse)``: a stride-1 :class:`SparseTensor` whose voxel j has
        ``coords[j] = [b, floor(p / voxel_size)]`` and
        ``feats[j] = mean{f_i : point i falls in voxel j}``, and ``inverse``
        (N,) int64 with ``inverse[i]`` = voxel of point i (so
        ``tensor.feats[inverse]`` maps voxel features back to points, in the
        concatenated point order).
    """
    if isinstance(points, (list, tuple)):
        if not isinstance(feats, (list, tuple)) or len(feats) != len(points):
            raise ValueError("list of points needs a list of feats of the same length")
        batch = torch.cat(
            [torch.full((len(p),), i, dtype=torch.int64) for i, p in enumerate(points)]
        )
        pts = torch.cat(list(points))
        fts = torch.cat(list(feats))
    else:
        pts = points
        fts = feats  # type: ignore[assignment]
        if batch is None:
            batch = torch.zeros(len(pts), dtype=torch.int64)
    if pts.ndim != 2 or pts.shape[1] != 3 or fts.shape[0] != pts.shape[0]:
        raise ValueError("points must be (N, 3) with feats (N, C)")
    vox = torch.floor(pts / voxel_size).to(torch.int64)
    coords = torch.cat([batch.to(torch.int64).view(-1, 1), vox], dim=1)
    keys = coord_hash(coords)
    # unique() returns sorted keys; the inverse index groups points per voxel.
    ukeys, inverse = torch.unique(keys, sorted=True, return_inverse=True)
    M = ukeys.shape[0]
    counts = torch.zeros(M, dtype=fts.dtype).index_add_(
        0, inverse, torch.ones_like(inverse, dtype=fts.dtype)
    )
    sums = fts.new_zeros((M, fts.shape[1])).index_add_(0, inverse, fts)
    out = SparseTensor(coord_unhash(ukeys), sums / counts[:, None], 1)
    out.cache["keys"] = ukeys
    return out, inverse
