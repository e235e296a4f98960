"""Grasp detectors: the :class:`Detector` contract, its inputs, and the registry.

Built-in detectors live in submodules (``oracle``, ``antipodal``) and register themselves
when the registry first looks them up; importing this package imports none of them.
"""

from simbench.api.detector import Detector, DetectorLike, Observation, Privileged
from simbench.api.registry import (
    ENTRY_POINT_GROUP,
    UnknownDetectorError,
    get_detector,
    list_detectors,
    register,
)

__all__ = [
    "Detector",
    "DetectorLike",
    "Observation",
    "Privileged",
    "ENTRY_POINT_GROUP",
    "UnknownDetectorError",
    "get_detector",
    "list_detectors",
    "register",
]
