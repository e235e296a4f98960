"""LocNet + ViewAngleNet: per-pixel grasp-location heatmap and view-angle classes from RGB-D.

Source: Chu, Zhu & Lin, "Intelligent 6-DoF Robotic Grasping and Manipulation System Using
Deep Learning" (docs/references.md key ``Chu et al.``), with its feasible grasp search.
Inputs: RGB, noisy depth, K, world_T_cam; not privileged.
Simplified: one 0.4 M-parameter U-Net with two heads on 80 × 60 RGB-D blocks (+ normals),
trained from scratch on a CPU (the paper: two ResNet-50 FPN nets, ImageNet-pretrained).
Weights and card: simbench/policies/locnet/model.pt and simbench/policies/locnet/model_card.md,
docs/detectors/locnet.md.

Modules: ``targets`` (input + training targets), ``net`` (encoder-decoder CNN), ``data``
(dataset views), ``train`` (loop), ``evaluate`` (held-out numbers), ``card`` (model card),
``cli`` (``simbench train locnet``), ``search`` (network outputs → grasps). The detector is
:mod:`simbench.detectors.locnet.detector`.
"""
