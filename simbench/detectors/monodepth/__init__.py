"""Monodepth: RGB-only grasping through a learned monocular depth estimate, then ``antipodal``.

Source: the premise of Tan et al., "Attention-Based Grasp Detection With Monocular Depth
Estimation", IEEE Access (docs/references.md key ``Tan et al.``).
Inputs: RGB, K and world_T_cam (with the table plane as scale prior); never the sensor depth;
not privileged.
Simplified: one small U-Net trained from scratch (the paper: DPT + iDisc), the second estimate
is the mirrored image; the paper's attention fusion and VoteGrasp are not implemented — the
classical ``antipodal`` detector runs on the predicted cloud.
Weights and card: simbench/policies/monodepth/model.pt and simbench/policies/monodepth/model_card.md,
docs/detectors/monodepth.md.

- :mod:`geometry`: camera-geometry inputs (table-plane depth prior, resolution changes);
- :mod:`net`: the compact encoder-decoder :class:`~simbench.detectors.monodepth.net.DepthNet`;
- :mod:`predict`: full-frame depth from an RGB image with Tan et al.'s two-estimate
  refinement (eqs. 1-3);
- :mod:`losses`, :mod:`data`, :mod:`train`, :mod:`cli`: training on a simbench dataset;
- :mod:`evaluate`: AbsRel / RMSE / δ on a split, against the sensor's noisy depth.

The detector that uses it is :mod:`simbench.detectors.monodepth.detector`. Nothing here imports
MuJoCo.
"""
