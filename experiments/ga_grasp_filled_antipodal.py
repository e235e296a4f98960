"""Diagnostic only: the antipodal sampler on depth with ga_grasp's input hole filling.

Answers "does the classical baseline gain as much from filling glass's dense holes?" —
`simbench eval-ap --detector "filled_antipodal:FilledAntipodal" ...` with this folder on
PYTHONPATH. Not a registered detector: simbench's `antipodal` stays the depth-only sampler.
"""
from __future__ import annotations

import dataclasses

from simbench.api.detector import Observation
from simbench.api.grasps import GraspSet
from simbench.detectors.antipodal import AntipodalDetector
from simbench.geometry.depth_holes import fill_dense_holes


class FilledAntipodal(AntipodalDetector):
    def __init__(self, fill_px: int = 15, min_share: float = 0.3, **kw) -> None:
        super().__init__(**kw)
        self.fill_px, self.min_share = fill_px, min_share

    def detect(self, obs: Observation) -> GraspSet:
        depth = fill_dense_holes(obs.depth, self.fill_px, self.min_share)
        return super().detect(dataclasses.replace(obs, depth=depth))
