"""Offline grasp datasets and GraspNet-style AP (docs/dataset.md).

- :mod:`raycast`, :mod:`force_closure`: exact closing-line casting, two-contact antipodal test;
- :mod:`labels` (object level, cached), :mod:`scene_labels` (scene level, A.2.3);
- :mod:`protocol`: the gripper, samples and checks shared by labels and evaluation;
- :mod:`views`, :mod:`storage`, :mod:`generate`: rendering, on-disk format, the generator;
- :mod:`ap`: ``simbench eval-ap``; :mod:`cli`: the two sub-commands.
"""
