"""Depth error of the monodepth network on a dataset split, beside the sensor's noisy depth.

``python -m simbench.detectors.monodepth.evaluate --data DIR [--split test] [--weights PATH] [--card]``

Per view, at the camera's full resolution, against ``depth_clean`` (true depth, glass
included; pixels with a target: 0 < d < 2 m), three estimates are scored:

- ``monodepth D̄``: the mean of the two flip estimates everywhere (τ = ∞);
- ``monodepth``: Tan et al.'s refined depth (eq. 3, holes where δ ≥ τ) — what the detector gets;
- ``sensor``: the dataset's noisy ``depth`` (the suite's noise model), what ``antipodal`` gets;

on four pixel sets: all, object pixels, transparent-object pixels, opaque-object pixels.
Metrics are pooled over the pixels of all views (Eigen et al. 2014 definitions), over the
pixels an estimate covers (depth > 0):

    AbsRel = mean |d̂ − d| / d,  RMSE = sqrt(mean (d̂ − d)²),  δ<t = mean[max(d̂/d, d/d̂) < t]

plus ``coverage`` (share of target pixels covered) and ``≤1 cm`` (share of *all* target
pixels within 1 cm: holes count as misses) — δ < 1.25 is ±12 cm at 0.5 m, far looser than
grasping needs.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from simbench.dataset.storage import read_view
from simbench.detectors.monodepth.data import TARGET_MAX_M, split_views
from simbench.detectors.monodepth.predict import DEFAULT_TAU_M, load_depth_model, predict_depth

__all__ = ["DepthStats", "evaluate", "main"]

ESTIMATES = ("monodepth D̄", "monodepth", "sensor")
REGIONS = ("all", "objects", "transparent", "opaque objects")
CARD_HEADING = "## Measured depth error"


@dataclass
class DepthStats:
    """Pixel-pooled sums of one (estimate, region) cell."""

    n: int = 0          # target pixels
    covered: int = 0
    abs_rel: float = 0.0
    sq: float = 0.0
    d125: int = 0
    d105: int = 0
    cm1: int = 0

    def add(self, pred: NDArray[np.float32], gt: NDArray[np.float32]) -> None:
        cov = pred > 0
        p, g = pred[cov].astype(np.float64), gt[cov].astype(np.float64)
        ratio = np.maximum(p / g, g / p)
        self.n += gt.size
        self.covered += int(cov.sum())
        self.abs_rel += float((np.abs(p - g) / g).sum())
        self.sq += float(((p - g) ** 2).sum())
        self.d125 += int((ratio < 1.25).sum())
        self.d105 += int((ratio < 1.05).sum())
        self.cm1 += int((np.abs(p - g) <= 0.01).sum())

    def row(self) -> dict[str, float]:
        c = max(self.covered, 1)
        return {"pixels": self.n, "coverage": self.covered / max(self.n, 1),
                "AbsRel": self.abs_rel / c, "RMSE_m": float(np.sqrt(self.sq / c)),
                "d<1.25": self.d125 / c, "d<1.05": self.d105 / c, "<=1cm": self.cm1 / max(self.n, 1)}


@dataclass
class EvalResult:
    """Per (estimate, region) stats, views scored, mean network time per frame."""

    stats: dict[tuple[str, str], DepthStats] = field(default_factory=dict)
    views: int = 0
    predict_s: float = 0.0

    def table(self) -> str:
        lines = ["| estimate | pixels | coverage | AbsRel | RMSE (m) | δ<1.25 | δ<1.05 | ≤1 cm (holes = miss) |",
                 "|---|---|---|---|---|---|---|---|"]
        for region in REGIONS:
            for est in ESTIMATES:
                s = self.stats.get((est, region))
                if s is None or s.n == 0:
                    continue
                r = s.row()
                lines.append(f"| {est}, {region} | {r['pixels']:,} | {r['coverage']:.3f} | {r['AbsRel']:.4f} | "
                             f"{r['RMSE_m']:.4f} | {r['d<1.25']:.4f} | {r['d<1.05']:.4f} | {r['<=1cm']:.3f} |")
        return "\n".join(lines)


def evaluate(data_dir: Path, weights: Path, split: str = "test", tau: float = DEFAULT_TAU_M,
             tracks: tuple[str, ...] | None = None, max_views: int | None = None,
             log=None) -> EvalResult:
    """Score every view of ``split`` (or the first ``max_views``, spread over the list)."""
    model = load_depth_model(weights)
    refs = split_views(data_dir, split, tracks)
    if max_views is not None and max_views < len(refs):
        refs = [refs[i] for i in np.linspace(0, len(refs) - 1, max_views).round().astype(int)]
    res = EvalResult()
    for k, ref in enumerate(refs):
        v = read_view(ref.path)
        gt = v["depth_clean"]
        t0 = time.perf_counter()
        pred = predict_depth(model, v["rgb"], v["K"], v["world_T_cam"], ref.table_z, tau)
        res.predict_s += time.perf_counter() - t0
        kinds = np.array([*ref.materials, "none"])  # index −1 → "none"
        seg = v["segmentation"]
        kind = kinds[np.where(seg >= 0, seg, len(kinds) - 1)]
        target = (gt > 0) & (gt < TARGET_MAX_M)
        regions = {"all": target, "objects": target & (seg >= 0),
                   "transparent": target & (kind == "transparent"),
                   "opaque objects": target & (seg >= 0) & (kind != "transparent")}
        estimates = {"monodepth D̄": pred.mean, "monodepth": pred.depth, "sensor": v["depth"]}
        for est, d in estimates.items():
            for region, m in regions.items():
                res.stats.setdefault((est, region), DepthStats()).add(d[m], gt[m])
        res.views += 1
        if log and (k + 1) % 20 == 0:
            log(f"{k + 1}/{len(refs)} views")
    res.predict_s /= max(res.views, 1)
    return res


def _update_card(card: Path, text: str) -> None:
    body = card.read_text() if card.is_file() else ""
    head = body.split(CARD_HEADING)[0].rstrip()
    card.write_text(f"{head}\n\n{text}\n")


def main(argv: list[str] | None = None) -> int:
    """Command line (module doc); bad input is a one-line error, exit 2."""
    ap = argparse.ArgumentParser(prog="python -m simbench.detectors.monodepth.evaluate", description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="dataset folder written by `simbench dataset generate`")
    ap.add_argument("--split", default="test", choices=["train", "test", "all"], help="split (default test)")
    ap.add_argument("--weights", default=None, help="model.pt (default: the shipped simbench/policies/monodepth/model.pt)")
    ap.add_argument("--tau", type=float, default=DEFAULT_TAU_M, help=f"refinement threshold τ, m (default {DEFAULT_TAU_M})")
    ap.add_argument("--tracks", default=None, help="comma list of tracks (default all)")
    ap.add_argument("--max-views", type=int, default=None, help="score at most N views, spread over the split")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    ap.add_argument("--card", default=None, help="write the table into this model card's 'Measured depth error' section")
    args = ap.parse_args(argv)
    torch.set_num_threads(max(1, args.threads))
    try:
        from simbench.api.weights import policy_path

        weights = Path(args.weights) if args.weights else policy_path("monodepth")
        if not weights.is_file():
            raise ValueError(f"no weights file {weights}")
        tracks = tuple(args.tracks.split(",")) if args.tracks else None
        res = evaluate(Path(args.data), weights, args.split, args.tau, tracks, args.max_views,
                       log=lambda s: print(s, file=sys.stderr, flush=True))
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cmd = " ".join(["python -m simbench.detectors.monodepth.evaluate", *(argv if argv is not None else sys.argv[1:])])
    text = (f"{CARD_HEADING}\n\n`{cmd}` — split `{args.split}`, {res.views} views, τ = {args.tau} m, "
            f"network time {res.predict_s * 1000:.0f} ms per frame ({args.threads} thread(s), two passes).\n\n"
            f"{res.table()}")
    print(text)
    if args.card:
        _update_card(Path(args.card), text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
