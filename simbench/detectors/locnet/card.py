"""``model_card.md`` of a trained LocNet: data, config, steps, wall time, losses, held-out numbers."""

from __future__ import annotations

import csv
import json
import platform
from pathlib import Path
from typing import Any

__all__ = ["loss_summary", "model_card"]


def loss_summary(log_path: Path, window: int = 20) -> dict[str, tuple[float, float]]:
    """``{column: (mean of the first window steps, mean of the last window steps)}``."""
    with Path(log_path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, tuple[float, float]] = {}
    for k in ("loss", "L_loc", "L_va"):
        vals = [float(r[k]) for r in rows]
        if vals:
            out[k] = (sum(vals[:window]) / len(vals[:window]), sum(vals[-window:]) / len(vals[-window:]))
    return out


def _fmt(metrics: dict[str, float] | None) -> str:
    if not metrics:
        return "not evaluated"
    return ", ".join(f"{k} = {v:.3f}" if k not in ("views", "va_pixels") else f"{k} = {int(v)}"
                     for k, v in metrics.items())


def model_card(data_dir: Path, config: dict[str, Any], settings: dict[str, Any], steps: int,
               wall_total_s: float, n_views: int, n_params: int, log_path: Path,
               test_metrics: dict[str, float] | None, train_metrics: dict[str, float] | None) -> str:
    """Markdown card; every number in it is measured by the run that writes it."""
    ls = loss_summary(log_path)
    losses = "; ".join(f"{k} {a:.4f} → {b:.4f}" for k, (a, b) in ls.items())
    return f"""# LocNet + ViewAngleNet model card (simbench)

Source paper: Chu, Zhu & Lin, "Intelligent 6-DoF Robotic Grasping and Manipulation System
Using Deep Learning" (docs/references.md). Trained by `simbench train locnet`
(simbench/detectors/locnet/train.py); detector `locnet` (simbench/detectors/locnet/detector.py); card of the
method and its simplifications: docs/detectors/locnet.md.

| field | value |
|---|---|
| data | `{data_dir}` (split `train`, {n_views} views) |
| steps | {steps} (batch size {settings['batch_size']} views, \
{settings['pixels_per_view']} view-angle pixels per view) |
| optimiser | Adam, lr {settings['lr']}, cosine decay |
| seed | {settings['seed']} |
| device | cpu ({platform.processor() or platform.machine()}), 1 thread |
| parameters | {n_params:,} |
| training wall time | {wall_total_s:.1f} s (sum over all runs/resumes) |
| loss, mean of first → last 20 steps | {losses} |
| held-out (test split) | {_fmt(test_metrics)} |
| training split (same metrics) | {_fmt(train_metrics)} |

Metrics: simbench/detectors/locnet/evaluate.py (peak precision = share of the 10 best heatmap peaks
within ~1.5 low-res px of a visible labelled grasp point, `chance` = share of pixels that are;
va_top1/top5 = best/5 best view-angle classes among a labelled pixel's classes, `va_prior_top1`
= a constant most-frequent-class guess). Grasp AP (GraspNet protocol) is not in this card.
Per-step losses: `train_log.csv` beside this card.

Config (`LocNetConfig`):

```json
{json.dumps(config, indent=1)}
```
"""
