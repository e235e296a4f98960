"""GR-ConvNet (Kumra et al., IROS 2020): RGB-D planar grasp CNN, shipped weights.

A 224 × 224 RGB-D crop → generative residual conv net → quality, angle and width maps → Q
peaks → top-down grasps along the camera's optical axis (simbench/detectors/planar/,
docs/detectors/grconvnet.md). Loads ``simbench/policies/grconvnet/model.pt`` by default, or
``weights=PATH``. Reads only RGB, depth and K.
"""
from __future__ import annotations

from simbench.api.registry import register
from simbench.detectors.planar.detector import PlanarDetector

__all__ = ["GRConvNetDetector"]


@register("grconvnet")
class GRConvNetDetector(PlanarDetector):
    """GR-ConvNet: RGB-D → Q/angle/width maps → top-down grasps (trained weights)."""

    arch = "grconvnet"
