"""Views of a simbench grasp dataset as LocNet examples, and their batching.

:class:`LocNetViews` lists the complete views of a split (``simbench.detectors.ga_grasp.data.list_views``:
a scene counts once its ``scene.json`` exists), turns each into
:class:`~simbench.detectors.locnet.targets.ViewTargets` once and keeps it in memory (float16 input and
heatmap, ≈ 0.1 MB a view), optionally also on disk under ``cache_dir`` so that a resumed run
does not decode the views again. :func:`make_batch` stacks views, applies the seeded colour
jitter (Chu et al. §4.2: "colour jittering") and samples the pixels whose view-angle
multi-hot targets the step trains on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from simbench.dataset.storage import list_views, read_view, view_labels
from simbench.detectors.locnet.targets import SCALE, ViewTargets, build_targets, multi_hot
from simbench.files import atomic_path

__all__ = ["LocNetViews", "make_batch"]

POS_HEAT = 0.3   # pixels with a heatmap target ≥ this are view-angle training pixels
CACHE_VERSION = 2  # bump when ViewTargets' contents change (v2: 8-channel input, scores)


class LocNetViews:
    """Examples of one split: ``views.get(i)`` → :class:`ViewTargets` (cached)."""

    def __init__(self, root: str | Path, split: str = "train", cache_dir: str | Path | None = None,
                 scale: int = SCALE) -> None:
        self.root = Path(root)
        self.views = list_views(self.root, split)
        if not self.views:
            raise ValueError(f"no complete views in split {split!r} of {self.root}")
        self.scale = scale
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self._mem: dict[int, ViewTargets] = {}
        self._labels: dict[Path, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.views)

    def source(self, i: int) -> str:
        track, scene, path = self.views[i]
        return f"{track}/scene_{scene:04d}/{path.name}"

    def _build(self, i: int) -> ViewTargets:
        _, _, path = self.views[i]
        if path.parent not in self._labels:
            self._labels[path.parent] = np.load(path.parent / "labels.npy")
        view = read_view(path)
        t = build_targets(view, view_labels(self._labels[path.parent], view).array, self.scale)
        return ViewTargets(t.x.astype(np.float16), t.heat.astype(np.float16), t.label_uv,
                           t.label_cls, t.label_score)

    def get(self, i: int) -> ViewTargets:
        if i in self._mem:
            return self._mem[i]
        cached = None
        if self.cache_dir is not None:
            name = self.source(i).replace("/", "_") + f".s{self.scale}.v{CACHE_VERSION}.npz"
            cached = self.cache_dir / name
        if cached is not None and cached.is_file():
            with np.load(cached) as z:
                t = ViewTargets(z["x"], z["heat"], z["label_uv"], z["label_cls"], z["label_score"])
        else:
            t = self._build(i)
            if cached is not None:
                cached.parent.mkdir(parents=True, exist_ok=True)
                # Per-process temporary name: two trainings may share one cache folder.
                with atomic_path(cached, suffix=".npz") as tmp:
                    np.savez(tmp, x=t.x, heat=t.heat, label_uv=t.label_uv, label_cls=t.label_cls,
                             label_score=t.label_score)
        self._mem[i] = t
        return t


def make_batch(items: list[ViewTargets], rng: np.random.Generator, num_classes: int,
               pixels_per_view: int = 64, jitter: bool = True) -> dict[str, torch.Tensor]:
    """Stack views into tensors: ``x`` (B, 8, h, w), ``heat`` (B, h, w), and for the
    view-angle loss ``b, v, u`` (P,) pixel indices with ``va`` (P, V·A) score-valued
    multi-hot targets (:func:`~simbench.detectors.locnet.targets.multi_hot`).

    Jitter (per view): RGB channels ``c' = (c·k + β)``, contrast ``k ~ U(0.8, 1.2)``,
    brightness ``β ~ U(−0.1, 0.1)`` (channels are RGB/255 − 0.5). Pixels: up to
    ``pixels_per_view`` drawn without replacement among those with heat ≥ ``POS_HEAT``.
    """
    x = np.stack([it.x.astype(np.float32) for it in items])
    if jitter:
        k = rng.uniform(0.8, 1.2, size=(len(items), 1, 1, 1))
        beta = rng.uniform(-0.1, 0.1, size=(len(items), 1, 1, 1))
        x[:, :3] = np.clip(x[:, :3] * k + beta, -0.5, 0.5)
    heat = np.stack([it.heat.astype(np.float32) for it in items])
    bs, vs, us, vas = [], [], [], []
    for b, it in enumerate(items):
        v, u = np.nonzero(heat[b] >= POS_HEAT)
        if v.size == 0:
            continue
        pick = rng.choice(v.size, size=min(pixels_per_view, v.size), replace=False)
        v, u = v[pick], u[pick]
        vas.append(multi_hot(np.stack([u, v], 1), it.label_uv, it.label_cls, num_classes,
                             label_score=it.label_score))
        bs.append(np.full(v.size, b))
        vs.append(v)
        us.append(u)
    cat = (lambda a, dt: torch.from_numpy(np.concatenate(a).astype(dt))) if bs else None
    return {
        "x": torch.from_numpy(x),
        "heat": torch.from_numpy(heat),
        "b": cat(bs, np.int64) if cat else torch.zeros(0, dtype=torch.int64),
        "v": cat(vs, np.int64) if cat else torch.zeros(0, dtype=torch.int64),
        "u": cat(us, np.int64) if cat else torch.zeros(0, dtype=torch.int64),
        "va": cat(vas, np.float32) if cat else torch.zeros(0, num_classes),
    }
