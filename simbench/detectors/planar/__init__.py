"""Planar (image-space) grasp CNNs: GG-CNN and GR-ConvNet (seed 003 and the papers it cites).

Modules, one job each:

- :mod:`~simbench.detectors.planar.rectangles` — 6-DoF dataset labels → planar grasps → the GG-CNN
  target maps (Q, cos 2θ, sin 2θ, width);
- :mod:`~simbench.detectors.planar.crops` — centre crop / resize, depth inpainting, normalisation;
- :mod:`~simbench.detectors.planar.nets` — the two networks;
- :mod:`~simbench.detectors.planar.decode` — maps → peaks → 6-DoF top-down camera-frame grasps;
- :mod:`~simbench.detectors.planar.data` — the training set (views → network inputs + targets);
- :mod:`~simbench.detectors.planar.train` / :mod:`~simbench.detectors.planar.cli` — ``simbench train ggcnn|grconvnet``;
- :mod:`~simbench.detectors.planar.detector` — the shared detector behind ``ggcnn`` and ``grconvnet``.

Nothing here imports MuJoCo.
"""
