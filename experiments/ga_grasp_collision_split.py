"""Where a detector's AP-taken grasps collide on the transparent track, and why.

For each view, the grasps the AP protocol takes (simbench.evaluation.ap.taken_grasps: NMS,
≤ 10 per object, top 50) are split by the material of their owner (nearest true object;
on table4's transparent track every object is glass) and whether the true scene collides with
them; colliding grasps by the first gripper part
that hits (fingers, palm, camera, table) and whether the full 85 mm opening would have
cleared it (then the width was too narrow); all grasps by how far the grasp centre lies from the
owner's true surface (a centre off the surface means the grasp sits on misplaced depth).

    python experiments/ga_grasp_collision_split.py DETECTOR SPLIT N_SCENES N_VIEWS
"""
from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from simbench.api.registry import get_detector
from simbench.dataset.scene_labels import rows_to_poses
from simbench.dataset.storage import read_view, view_path
from simbench.evaluation.ap import _observation, _scene_geometry, taken_grasps
from simbench.geometry.box_query import points_in_boxes
from simbench.geometry.gripper import collision_free, gripper_boxes
from simbench.world.suite import load_suite, stable_seed

PARTS = ("finger", "finger", "palm", "camera")


def first_part(geo, poses, widths, depths) -> list[str]:
    """Name of the first AP-gripper part that hits the true scene, per (colliding) grasp."""
    from simbench.dataset.protocol import AP_GEOMETRY, TABLE_MARGIN

    # The table rule alone: collision_free with no scene points.
    low = ~collision_free(np.zeros((0, 3)), poses, widths, depths, geo.table_height + TABLE_MARGIN,
                          sweep=0.0, geometry=AP_GEOMETRY)
    names = np.where(low, "table", "none").astype(object)
    c, h = gripper_boxes(widths, depths, AP_GEOMETRY, 0.0)
    for b in range(c.shape[1]):
        hit = points_in_boxes(geo.tree, geo.samples, poses, c[:, b:b + 1], h[:, b:b + 1], count=False) > 0
        names[(names == "none") & hit] = PARTS[b]
    return list(names)


def main(spec: str, split: str, n_scenes: int, n_views: int, root: str = "data/table4-grasp") -> None:
    root_p = Path(root)
    suite = load_suite(root_p / "suite.toml")
    scenes = json.loads((root_p / "split.json").read_text())["transparent"][split][:n_scenes]
    det = get_detector(spec)
    c: Counter = Counter()
    for scene in scenes:
        geo, meta, assets = _scene_geometry(suite, "transparent", scene, root_p)
        kinds = [o["material"] for o in meta["objects"]]
        for v in range(n_views):
            view = read_view(view_path(root_p, "transparent", scene, v))
            det.reset(int(stable_seed(suite.name, "transparent", scene, v, "detector").generate_state(1)[0]))
            gs = det.detect(_observation(view, meta, assets, False))
            if len(gs) == 0:
                continue
            rows, owner = taken_grasps(geo, gs, view["world_T_cam"])
            P = rows_to_poses(rows)
            free = geo.collision_free(P, rows[:, 1], rows[:, 3])
            part = np.array(["free"] * len(rows), dtype=object)
            if (~free).any():
                part[~free] = first_part(geo, P[~free], rows[~free, 1], rows[~free, 3])
            off, _ = geo.tree.query(rows[:, 13:16])
            # Would a colliding grasp be free at the full 85 mm opening (its width was too narrow)?
            wide = geo.collision_free(P, np.full(len(rows), 0.085), rows[:, 3])
            for o, p, d, f85 in zip(owner, part, off, wide):
                if p != "free":
                    p += " (free at 85 mm)" if f85 else " (also at 85 mm)"
                c[(kinds[o], p, "centre > 1 cm off" if d > 0.01 else "centre on surface")] += 1
    total = sum(c.values())
    print(f"{spec}: {total} taken grasps, transparent {split} scenes {scenes[0]}..{scenes[-1]}, {n_views} views")
    for k in sorted(c):
        print(f"  owner {k[0]:<12} {k[1]:<24} {k[2]:<18} {c[k]:>5}  ({100 * c[k] / total:.1f} %)")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
