"""HUDR: segmentation → DBSCAN → RANSAC top plane → corner grasp (classical, no learning).

Source: Yin et al., "RGB-D-Based Robotic Grasping in Fusion Application Environments",
Applied Sciences 2022 (docs/references.md key ``Yin et al.``).
Inputs: RGB, noisy depth, K, world_T_cam; not privileged.
Simplified: a classical segmenter stands in for UOIS (no UOIS weights offline); one frame per
attempt, so no five-frame intersection; 2F-85 candidates instead of the paper's three-finger
grasp; glass instances get stand-in obstacle columns (ours).
Weights and card: none (no learning); docs/detectors/hudr.md.

- :mod:`~simbench.detectors.hudr.segmentation`: classical instance segmentation and table plane;
- :mod:`~simbench.detectors.hudr.planes`: DBSCAN, the consistency check, RANSAC planes;
- :mod:`~simbench.detectors.hudr.grasp_from_plane`: the paper's corner construction;
- :mod:`~simbench.detectors.hudr.candidates`: scored, collision-checked 2F-85 candidates;
- :mod:`~simbench.detectors.hudr.glass`: stand-in obstacle points for glass instances;
- :mod:`~simbench.detectors.hudr.detector`: :class:`HUDRDetector`, which chains them (``hudr``).
"""
