"""Object-label time of two source trees, alternated: ``python experiments/label_speed.py OLD NEW``.

Labels the first three objects of table4 scene 171 of each track (``label_object`` at the
default ``LabelParams``) in a fresh process per tree and round, one BLAS thread, and prints
the wall time and a SHA-1 over every label array: equal hashes mean identical labels.
"""
from __future__ import annotations

import os
import subprocess
import sys

CODE = r'''
import sys, time, hashlib
sys.path.insert(0, sys.argv[1])
import numpy as np, simbench
assert simbench.__file__.startswith(sys.argv[1]), simbench.__file__
from simbench.dataset.labels import label_object
from simbench.world.scene import build_scene
from simbench.world.suite import load_suite
suite, meshes = load_suite("table4"), []
for track in ("general", "transparent"):
    meshes += [(a.visual.vertices, a.visual.faces) for a in build_scene(suite, track, 171).assets][:3]
t0, h = time.perf_counter(), hashlib.sha1()
for v, f in meshes:
    lab = label_object(v, f)
    for a in (lab.point, lab.rot, lab.depth, lab.width, lab.mu):
        h.update(np.ascontiguousarray(a).tobytes())
print(f"{time.perf_counter() - t0:.1f} s for {len(meshes)} objects, labels sha1 {h.hexdigest()[:12]}")
'''


def main(trees: list[str], rounds: int = 2) -> None:
    env = {**os.environ, "MUJOCO_GL": "egl", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)
    for _ in range(rounds):
        for tree in trees:
            out = subprocess.run([sys.executable, "-c", CODE, os.path.abspath(tree)],
                                 capture_output=True, text=True, env=env)
            print(tree, out.stdout.strip() if out.returncode == 0 else out.stderr[-400:], flush=True)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: python experiments/label_speed.py TREE [TREE ...]")
    main(sys.argv[1:])
