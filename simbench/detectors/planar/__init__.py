"""Planar: image-space grasp CNNs (GG-CNN, GR-ConvNet), Q/angle/width maps → top-down grasps.

Source: GG-CNN (Morrison et al., RSS 2018) and GR-ConvNet (Kumra et al., IROS 2020), as used
on GraspNet data in the AAU handover thesis (docs/references.md keys ``GG-CNN``,
``GR-ConvNet``, ``AAU handover thesis``).
Inputs: ``ggcnn`` noisy depth and K; ``grconvnet`` RGB, noisy depth and K; not privileged.
Simplified: trained for minutes on a CPU on simbench's dataset (planar grasps from 6-DoF
labels within 30° of the optical axis); the centre 480² square resized; GR-ConvNet at C = 16.
Weights and card: simbench/policies/ggcnn/model.pt, simbench/policies/grconvnet/model.pt and the
model_card.md beside each; docs/detectors/ggcnn.md, docs/detectors/grconvnet.md.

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
