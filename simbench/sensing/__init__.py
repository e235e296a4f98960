"""Wrist RGB-D sensing: rendering, intrinsics, point clouds and normals, depth noise.

``RGBDCamera`` renders clean ``RGBDFrame`` s (OpenCV camera frame); ``DepthNoise`` turns the
clean depth into what a RealSense D435-like sensor reports, per material (docs/conventions.md).

Names are imported lazily (PEP 562 ``__getattr__``): ``simbench.geometry.pointcloud`` and the
noise models are pure numpy, so detectors may use them without pulling in MuJoCo, which only
``camera`` needs.
"""

import importlib
from typing import Any

_WHERE = {
    "Intrinsics": "camera", "RGBDCamera": "camera", "RGBDFrame": "camera",
    "camera_pose_opencv": "camera",
    "MODELS": "depth_noise", "DepthNoise": "depth_noise", "DepthNoiseConfig": "depth_noise",
    "depth_error_stats": "depth_stats",
    "D435Params": "noise_opaque", "axial_rms": "noise_opaque",
    "SpecularParams": "noise_specular",
    "TransparentParams": "noise_transparent",
    "depth_to_points": "pointcloud", "depth_to_valid_points": "pointcloud",
    "normals_from_depth": "pointcloud", "transform_points": "pointcloud",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'simbench.sensing' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"simbench.sensing.{_WHERE[name]}"), name)
    globals()[name] = value
    return value
