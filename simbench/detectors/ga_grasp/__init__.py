"""GA-Grasp: geometry-aware sparse 3D U-Net 6-DoF grasp detector (RGB ⊕ normal ⊕ xyz voxels).

Source: GA-Grasp (TransCG-Grasp), docs/references.md key ``GA-Grasp``; GSNet / EconomicGrasp
conventions where the paper is silent.
Inputs: RGB, noisy depth (normals estimated from it), K, world_T_cam; not privileged.
Simplified: width multiplier 0.25 (1.9 M parameters) trained for 12,250 CPU steps of batch 1;
GSNet cylinder grouping in the head instead of EconomicGrasp's focal module; sparser labels
(24 views per point), spread to network views within 15°; simbench inference post-processing
(depth-hole filling, widths re-measured on the observed cloud).
Weights and card: simbench/policies/ga_grasp/model.pt and simbench/policies/ga_grasp/model_card.md,
docs/detectors/ga_grasp.md.

- :mod:`~simbench.detectors.ga_grasp.targets`: network input and training targets of one view;
- :mod:`~simbench.detectors.ga_grasp.net`: the sparse U-Net with pruning and FPS;
- :mod:`~simbench.detectors.ga_grasp.head`: view landscape, (angle × depth) score/width head;
- :mod:`~simbench.detectors.ga_grasp.losses`: the multi-task loss (GA-Grasp eq. 1);
- :mod:`~simbench.detectors.ga_grasp.data`: the dataset of views and batching;
- :mod:`~simbench.detectors.ga_grasp.train` / :mod:`~simbench.detectors.ga_grasp.cli`:
  ``simbench train ga_grasp``;
- :mod:`~simbench.detectors.ga_grasp.detector`: the ``ga_grasp`` detector.
"""
