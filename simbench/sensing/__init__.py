"""Wrist RGB-D sensing: rendering, intrinsics, point clouds and normals, depth noise.

``RGBDCamera`` renders clean ``RGBDFrame`` s (OpenCV camera frame); ``DepthNoise`` turns the
clean depth into what a RealSense D435-like sensor reports, per material (DESIGN §7).
"""
from simbench.sensing.camera import (
                                         Intrinsics,
                                         RGBDCamera,
                                         RGBDFrame,
                                         camera_pose_opencv,
)
from simbench.sensing.depth_noise import MODELS, DepthNoise, DepthNoiseConfig
from simbench.sensing.depth_stats import depth_error_stats
from simbench.sensing.noise_opaque import D435Params, axial_rms
from simbench.sensing.noise_specular import SpecularParams
from simbench.sensing.noise_transparent import TransparentParams
from simbench.sensing.pointcloud import (
                                         depth_to_points,
                                         depth_to_valid_points,
                                         normals_from_depth,
                                         transform_points,
)

__all__ = [
                                         "MODELS",
                                         "D435Params",
                                         "DepthNoise",
                                         "DepthNoiseConfig",
                                         "Intrinsics",
                                         "RGBDCamera",
                                         "RGBDFrame",
                                         "SpecularParams",
                                         "TransparentParams",
                                         "axial_rms",
                                         "camera_pose_opencv",
                                         "depth_error_stats",
                                         "depth_to_points",
                                         "depth_to_valid_points",
                                         "normals_from_depth",
                                         "transform_points",
]
