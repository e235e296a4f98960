"""GG-CNN (Morrison et al., RSS 2018): depth-only planar grasp CNN, shipped weights.

A 300 × 300 crop of the noisy depth → per-pixel quality, angle and width maps → Q peaks →
top-down grasps along the camera's optical axis (simbench/detectors/planar/, docs/detectors/ggcnn.md).
Loads ``simbench/policies/ggcnn/model.pt`` by default, or ``weights=PATH``. Reads only depth and K.
"""
from __future__ import annotations

from simbench.api.registry import register
from simbench.detectors.planar.detector import PlanarDetector

__all__ = ["GGCNNDetector"]


@register("ggcnn")
class GGCNNDetector(PlanarDetector):
    """GG-CNN: depth → Q/angle/width maps → top-down grasps (trained weights)."""

    arch = "ggcnn"
