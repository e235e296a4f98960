"""RGB-only depth for grasping (seed 001's premise): a learned monocular depth estimator.

- :mod:`geometry`: camera-geometry inputs (table-plane depth prior, resolution changes);
- :mod:`net`: the compact encoder-decoder :class:`~simbench.detectors.monodepth.net.DepthNet`;
- :mod:`predict`: full-frame depth from an RGB image with seed 001's two-estimate
  refinement (eqs. 1-3);
- :mod:`losses`, :mod:`data`, :mod:`train`, :mod:`cli`: training on a simbench dataset;
- :mod:`evaluate`: AbsRel / RMSE / δ on a split, against the sensor's noisy depth.

The detector that uses it is :mod:`simbench.detectors.monodepth.detector`. Nothing here imports
MuJoCo.
"""
