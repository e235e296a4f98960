"""Convex decomposition (CoACD) and an on-disk cache of convex-part lists.

Collision in MuJoCo uses the convex hull of each mesh geom, so a concave object needs a
list of convex parts. Arbitrary meshes go through CoACD (`convex_decompose`); procedural
objects build theirs exactly (simbench.world.families) and may use the same cache.

Cache layout: ``$SIMBENCH_CACHE/<namespace>/<sha256>.npz`` (default root
``~/.cache/simbench``; CoACD results live in the ``coacd`` namespace). The key hashes
everything that determines the result: the mesh bytes, the parameters and the CoACD
version. Files are written atomically (temp file + rename), so parallel workers may share
the cache.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from simbench.files import atomic_path


@dataclass
class CacheStats:
    """Process-wide hit/miss counters (tests and logs read them)."""

    hits: int = 0
    misses: int = 0


CACHE_STATS = CacheStats()


def cache_root() -> Path:
    """``$SIMBENCH_CACHE`` if set, else ``$XDG_CACHE_HOME/simbench``, else ``~/.cache/simbench``."""
    if os.environ.get("SIMBENCH_CACHE"):
        return Path(os.environ["SIMBENCH_CACHE"]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or "~/.cache").expanduser() / "simbench"


def cache_key(namespace: str, payload: Mapping[str, Any], *blobs: bytes) -> str:
    """sha256 over the namespace, a JSON-able payload (sorted keys) and raw byte blobs."""
    h = hashlib.sha256(namespace.encode())
    h.update(json.dumps(payload, sort_keys=True, default=float).encode())
    for blob in blobs:
        h.update(len(blob).to_bytes(8, "little"))
        h.update(blob)
    return h.hexdigest()


def _save_parts(path: Path, parts: list[trimesh.Trimesh]) -> None:
    arrays: dict[str, np.ndarray] = {"n": np.array(len(parts))}
    for i, p in enumerate(parts):
        arrays[f"v{i}"] = np.asarray(p.vertices, dtype=np.float64)
        arrays[f"f{i}"] = np.asarray(p.faces, dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, **arrays)


def _load_parts(path: Path) -> list[trimesh.Trimesh] | None:
    try:
        with np.load(path) as z:
            return [trimesh.Trimesh(z[f"v{i}"], z[f"f{i}"], process=False)
                    for i in range(int(z["n"]))]
    except (OSError, KeyError, ValueError):
        return None  # missing or corrupt: recompute


def cached_parts(namespace: str, key: str,
                 compute: Callable[[], list[trimesh.Trimesh]],
                 use_cache: bool = True) -> list[trimesh.Trimesh]:
    """Return the parts stored under `key`, computing and storing them on a miss."""
    if not use_cache:
        return compute()
    path = cache_root() / namespace / f"{key}.npz"
    parts = _load_parts(path) if path.exists() else None
    if parts is not None:
        CACHE_STATS.hits += 1
        return parts
    CACHE_STATS.misses += 1
    parts = compute()
    _save_parts(path, parts)
    return parts


def _coacd_version() -> str:
    try:
        return importlib.metadata.version("coacd")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def convex_decompose(mesh: trimesh.Trimesh, threshold: float = 0.05,
                     max_convex_hull: int = 16, preprocess_resolution: int = 50,
                     resolution: int = 2000, mcts_iterations: int = 150,
                     mcts_nodes: int = 20, preprocess_mode: str = "auto",
                     max_ch_vertex: int = 128, seed: int = 0,
                     use_cache: bool = True) -> list[trimesh.Trimesh]:
    """Decompose `mesh` into convex parts with CoACD, cached on disk.

    threshold is CoACD's concavity stop criterion (its default 0.05); max_convex_hull caps
    the part count (16 keeps MuJoCo's narrow phase cheap; -1 = unlimited); max_ch_vertex
    caps vertices per hull; preprocess_mode "off" skips CoACD's manifold remeshing (fine,
    and much faster, for meshes that are already watertight). The run is seeded, so
    results are reproducible. CoACD takes seconds to minutes per mesh (a 1.2k-face mug:
    ~90 s with the defaults on a loaded 2-core machine), hence the cache.
    """
    params: dict[str, Any] = {
        "threshold": threshold, "max_convex_hull": max_convex_hull,
        "preprocess_resolution": preprocess_resolution, "resolution": resolution,
        "mcts_iterations": mcts_iterations, "mcts_nodes": mcts_nodes,
        "preprocess_mode": preprocess_mode, "max_ch_vertex": max_ch_vertex, "seed": seed}
    verts = np.ascontiguousarray(mesh.vertices, dtype="<f8")
    faces = np.ascontiguousarray(mesh.faces, dtype="<i8")
    key = cache_key("coacd", {**params, "coacd": _coacd_version()},
                    verts.tobytes(), faces.tobytes())

    def run() -> list[trimesh.Trimesh]:
        import coacd  # imported lazily: loading its native library is slow-ish

        coacd.set_log_level("error")  # it logs every step at info level otherwise
        result = coacd.run_coacd(coacd.Mesh(verts, faces), **params)
        # Re-hull each part: guarantees convexity and outward normals.
        return [trimesh.convex.convex_hull(np.asarray(v)) for v, _ in result]

    return cached_parts("coacd", key, run, use_cache=use_cache)
