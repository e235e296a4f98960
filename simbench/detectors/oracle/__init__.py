"""Oracle: analytic antipodal grasps on the true meshes and poses (the benchmark's ceiling).

Source: no paper (simbench's reference); antipodal test of Nguyen 1988, as Dex-Net 2.0 uses
it (docs/references.md).
Inputs: privileged (``needs_privileged = True``): the true object meshes, poses and ids, the
table height, and ``world_T_cam`` to return camera-frame grasps; never RGB, depth or K.
Simplified: not a detector a robot could run; it shows what this robot, controller, physics
and judge allow when the scene is known exactly.
Weights and card: none (no learning); docs/detectors/oracle.md.

- :mod:`~simbench.detectors.oracle.detector`: :class:`OracleDetector`, registered as ``oracle``.
"""
