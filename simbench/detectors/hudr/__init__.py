"""HUDR (seed 004) building blocks: classical segmentation, DBSCAN, RANSAC planes, corner grasps.

The detector that chains them is :class:`simbench.detectors.hudr.detector.HUDRDetector`.
"""
