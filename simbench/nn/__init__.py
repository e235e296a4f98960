"""Learning components (pure PyTorch): sparse voxel tensors and sparse 3D convolution."""

from simbench.nn.sparse_conv import (
    KernelMap,
    SparseBatchNorm,
    SparseConv3d,
    SparseConvTranspose3d,
    SparseLinear,
    SparseReLU,
    kernel_map,
    kernel_offsets,
)
from simbench.nn.sparse_tensor import SparseTensor, coord_hash, voxelize

__all__ = [
    "KernelMap",
    "SparseBatchNorm",
    "SparseConv3d",
    "SparseConvTranspose3d",
    "SparseLinear",
    "SparseReLU",
    "SparseTensor",
    "coord_hash",
    "kernel_map",
    "kernel_offsets",
    "voxelize",
]
