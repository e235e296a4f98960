"""Geometry helpers shared by detectors, the dataset's labels and sensing (numpy only).

- :mod:`~simbench.geometry.gripper`: the 2F-85's finger geometry and collision boxes;
- :mod:`~simbench.geometry.antipodal`: approach directions, grasp rotations, antipodal tests, NMS;
- :mod:`~simbench.geometry.pointcloud`: depth back-projection, normals, voxel down-sampling,
  table height;
- :mod:`~simbench.geometry.depth_holes`: filling invalid depth pixels.
"""
