"""On-disk format of a simbench grasp dataset (documented in docs/dataset.md).

::

    DIR/meta.json                      dataset: suite, tracks, scenes, views, resolution, seed,
                                       label parameters, format version
    DIR/suite.toml                     copy of the suite the scenes come from
    DIR/split.json                     train / test scene indices per track
    DIR/object_labels/<hash>.npz       object-level label cache (labels.py)
    DIR/<track>/scene_NNNN/labels.npy  (N, 17) float64 GraspNet rows, WORLD frame
    DIR/<track>/scene_NNNN/scene.json  objects, poses, table height, label count (written last)
    DIR/<track>/scene_NNNN/view_VVVV.npz   one compressed file per view

View files (``np.savez_compressed``): ``rgb`` (H, W, 3) uint8; ``depth`` noisy and
``depth_clean`` (H, W) uint16 in units of ``DEPTH_UNIT`` (0.1 mm; 0 = invalid);
``normals`` (H, W, 3) float16 (camera frame, from the clean depth, 0 = none);
``segmentation`` (H, W) int16 (scene object index, −1 none); ``K`` (3, 3);
``world_T_cam`` (4, 4, OpenCV axes); ``object_poses`` (N, 4, 4) world_T_object;
``object_ids`` (N,); ``label_index`` (M,) uint32 rows of ``labels.npy`` whose centre
projects into this image. Every file is written to a temporary name and renamed, so a file
that exists is complete.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GraspSet
from simbench.files import atomic_path, atomic_write

__all__ = [
    "DEPTH_UNIT",
    "FORMAT_VERSION",
    "atomic_json",
    "decode_depth",
    "list_views",
    "encode_depth",
    "read_view",
    "scene_dir",
    "view_labels",
    "view_path",
    "write_view",
]

DEPTH_UNIT = 1e-4           # metres per uint16 step
FORMAT_VERSION = 1


def scene_dir(root: Path, track: str, scene: int) -> Path:
    return Path(root) / track / f"scene_{scene:04d}"


def view_path(root: Path, track: str, scene: int, view: int) -> Path:
    return scene_dir(root, track, scene) / f"view_{view:04d}.npz"


def encode_depth(depth: NDArray[np.floating]) -> NDArray[np.uint16]:
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0)
    return np.clip(np.rint(d / DEPTH_UNIT), 0, 65535).astype(np.uint16)


def decode_depth(raw: NDArray[np.uint16]) -> NDArray[np.float32]:
    return (raw.astype(np.float32) * np.float32(DEPTH_UNIT)).astype(np.float32)


def atomic_json(path: Path, obj: Any) -> None:
    atomic_write(path, json.dumps(obj, indent=1))


def atomic_npy(path: Path, array: NDArray[Any]) -> None:
    with atomic_path(path, suffix=".npy") as tmp:
        np.save(tmp, array, allow_pickle=False)


def write_view(path: Path, *, rgb: NDArray[np.uint8], depth: NDArray[np.floating],
               depth_clean: NDArray[np.floating], normals: NDArray[np.floating],
               segmentation: NDArray[np.integer], K: NDArray[np.floating],
               world_T_cam: NDArray[np.floating], object_poses: NDArray[np.floating],
               object_ids: NDArray[np.integer], label_index: NDArray[np.integer]) -> None:
    """Write one view file atomically (see the module doc for the fields)."""
    with atomic_path(path, suffix=".npz") as tmp:
        _write_view(tmp, rgb=rgb, depth=depth, depth_clean=depth_clean, normals=normals,
                    segmentation=segmentation, K=K, world_T_cam=world_T_cam,
                    object_poses=object_poses, object_ids=object_ids, label_index=label_index)


def _write_view(tmp: Path, *, rgb: NDArray[np.uint8], depth: NDArray[np.floating],
                depth_clean: NDArray[np.floating], normals: NDArray[np.floating],
                segmentation: NDArray[np.integer], K: NDArray[np.floating],
                world_T_cam: NDArray[np.floating], object_poses: NDArray[np.floating],
                object_ids: NDArray[np.integer], label_index: NDArray[np.integer]) -> None:
    np.savez_compressed(
        tmp, rgb=np.asarray(rgb, dtype=np.uint8), depth=encode_depth(depth),
        depth_clean=encode_depth(depth_clean), normals=np.asarray(normals, dtype=np.float16),
        segmentation=np.asarray(segmentation, dtype=np.int16), K=np.asarray(K, dtype=np.float64),
        world_T_cam=np.asarray(world_T_cam, dtype=np.float64),
        object_poses=np.asarray(object_poses, dtype=np.float64),
        object_ids=np.asarray(object_ids, dtype=np.int64),
        label_index=np.asarray(label_index, dtype=np.uint32))


def read_view(path: Path) -> dict[str, NDArray[Any]]:
    """A view's arrays with depths decoded to float32 metres and normals to float32."""
    with np.load(path) as z:
        out = {k: z[k] for k in z.files}
    out["depth"] = decode_depth(out["depth"])
    out["depth_clean"] = decode_depth(out["depth_clean"])
    out["normals"] = out["normals"].astype(np.float32)
    out["segmentation"] = out["segmentation"].astype(np.int32)
    return out


def view_labels(labels_world: NDArray[np.float64], view: dict[str, NDArray[Any]]) -> GraspSet:
    """The view's labels as a camera-frame GraspSet (score = 1.1 − μ)."""
    rows = np.asarray(labels_world)[view["label_index"].astype(np.int64)]
    if len(rows) == 0:
        return GraspSet.empty()
    T = np.asarray(view["world_T_cam"], dtype=np.float64)
    Rc = T[:3, :3].T
    out = rows.copy()
    R = rows[:, 4:13].reshape(-1, 3, 3)
    out[:, 4:13] = np.einsum("ij,njk->nik", Rc, R).reshape(-1, 9)
    out[:, 13:16] = (rows[:, 13:16] - T[:3, 3]) @ Rc.T
    return GraspSet.from_array(out)


def list_views(root: Path, split: str = "train") -> list[tuple[str, int, Path]]:
    """``(track, scene, view_path)`` of every complete view of ``split`` (train/test/all).

    A scene counts once its ``scene.json`` exists (the generator writes it last).
    Raises ValueError for a folder that is not a dataset or an unknown split.
    """
    root = Path(root)
    sp = root / "split.json"
    if not (root / "meta.json").is_file() or not sp.is_file():
        raise ValueError(f"{root} is not a simbench dataset (no meta.json / split.json)")
    if split not in ("train", "test", "all"):
        raise ValueError(f"split must be train, test or all, got {split!r}")
    info = json.loads(sp.read_text())
    out: list[tuple[str, int, Path]] = []
    for track, parts in sorted((k, v) for k, v in info.items() if isinstance(v, dict)):
        scenes = parts.get("train", []) + parts.get("test", []) if split == "all" else parts.get(split, [])
        for s in sorted(int(x) for x in scenes):
            d = scene_dir(root, track, s)
            if not (d / "scene.json").is_file():
                continue
            out += [(track, s, p) for p in sorted(d.glob("view_*.npz"))]
    return out
