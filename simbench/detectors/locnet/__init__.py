"""LocNet + ViewAngleNet (seed 002): per-pixel grasp-location heatmap and view-angle classes
from RGB-D, and the paper's feasible grasp search. Modules: ``targets`` (input + training
targets), ``net`` (encoder-decoder CNN), ``data`` (dataset views), ``train`` (loop), ``evaluate``
(held-out numbers), ``card`` (model card), ``cli`` (``simbench train locnet``), ``search``
(network outputs → grasps). The detector is :mod:`simbench.detectors.locnet.detector`."""
