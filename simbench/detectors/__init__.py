"""Built-in grasp detectors, one folder (or module) per family; the registry finds them.

Each family holds its detector and everything only it uses: network, targets, data, training,
evaluation, model card. Families import the contract (:mod:`simbench.api`), the geometry
helpers (:mod:`simbench.geometry`) and the shared torch parts (:mod:`simbench.nn`), never the
harness. Importing this package imports no detector: :data:`simbench.api.registry.BUILTINS`
names each one's module, imported on first lookup.
"""
