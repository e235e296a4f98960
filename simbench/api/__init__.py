"""The detector contract: what a detector receives, what it returns, how it is found.

Pure numpy and the standard library: a detector written against this package never imports
MuJoCo, torch or the harness.

- :mod:`~simbench.api.detector`: :class:`Observation`, :class:`Privileged`, :class:`Detector`;
- :mod:`~simbench.api.grasps`: :class:`GraspSet` and grasp-frame conventions;
- :mod:`~simbench.api.records`: per-attempt and per-episode records, outcomes, parquet schema;
- :mod:`~simbench.api.registry`: ``@register``, ``get_detector``, plug-ins, ``NAME[key=value]``;
- :mod:`~simbench.api.config`: typed detector configurations filled from spec options;
- :mod:`~simbench.api.weights`: where shipped weights live, and their digest;
- :mod:`~simbench.api.materials`: the material kinds every layer names.
"""

from simbench.api.detector import Detector, DetectorLike, Observation, Privileged
from simbench.api.grasps import GraspSet
from simbench.api.registry import (
    ENTRY_POINT_GROUP,
    UnknownDetectorError,
    get_detector,
    list_detectors,
    register,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "Detector",
    "DetectorLike",
    "GraspSet",
    "Observation",
    "Privileged",
    "UnknownDetectorError",
    "get_detector",
    "list_detectors",
    "register",
]
