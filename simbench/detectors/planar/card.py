"""``model_card.md`` of a trained planar net: source paper, data, config, steps, losses, numbers."""
from __future__ import annotations

import dataclasses
import json
import platform
from typing import Any

import numpy as np

from simbench.detectors.planar.nets import NetConfig

__all__ = ["PAPERS", "SIMPLIFIED", "model_card", "loss_summary"]

PAPERS = {
    "ggcnn": "D. Morrison, P. Corke, J. Leitner, \"Closing the Loop for Robotic Grasping: A "
             "Real-time, Generative Grasp Synthesis Approach\", RSS 2018 (GG-CNN)",
    "grconvnet": "S. Kumra, S. Joshi, F. Sahin, \"Antipodal Robotic Grasping using Generative "
                 "Residual Convolutional Neural Network\", IROS 2020 (GR-ConvNet)",
}

SIMPLIFIED = {
    "ggcnn": [
        "architecture as the paper (62 420 parameters, 2×2 output convs)",
        "trained on simbench's offline dataset (docs/dataset.md), not Cornell/Jacquard: "
        "rectangles come from 6-DoF labels within 30° of the optical axis "
        "(simbench/detectors/planar/rectangles.py), views within 40° of vertical",
        "input: the largest centred square (480²) resized to 300² (AAU handover thesis §4.2.3), not a "
        "300 × 300 pixel crop",
        "augmentation: flips only (the paper: random rotations and zooms)",
        "a few minutes of single-thread CPU training, batch 4 (AAU handover thesis: batch 8–64, 50 epochs, GPU)",
    ],
    "grconvnet": [
        "width reduced for CPU: C channels instead of the paper's 32 (see config)",
        "trained on simbench's offline dataset (docs/dataset.md), not Cornell/Jacquard: "
        "rectangles come from 6-DoF labels within 30° of the optical axis "
        "(simbench/detectors/planar/rectangles.py), views within 40° of vertical",
        "input RGB-D: the largest centred square (480²) resized to 224² (AAU handover thesis §4.2.3)",
        "augmentation: flips only; no dropout; loss smooth L1 as the paper",
        "a few minutes of single-thread CPU training, batch 4 (the paper: GPU, many epochs)",
    ],
}


def loss_summary(rows: list[dict[str, Any]], window: int = 20) -> str:
    """``first / middle / last`` mean loss over ``window`` steps each."""
    if not rows:
        return "no steps"
    loss = np.array([float(r["loss"]) for r in rows])
    w = min(window, len(loss))
    mid = len(loss) // 2
    parts = [("first", loss[:w]), ("middle", loss[max(mid - w // 2, 0):mid + w // 2 + 1]),
             ("last", loss[-w:])]
    return ", ".join(f"{name} {w} steps {v.mean():.4f}" for name, v in parts)


def model_card(cfg: NetConfig, settings: dict[str, Any], steps: int, wall_total: float,
               rows: list[dict[str, Any]], metrics: dict[str, float], n_params: int) -> str:
    """The card's markdown text (every number measured by this run)."""
    name = cfg.arch
    held = ("not evaluated (no complete test-split views)" if not metrics.get("views") else
            f"{int(metrics['views'])} test views: loss {metrics['loss']:.4f}, top-1 hit "
            f"{100 * metrics['top1_hit']:.1f} % (simbench/detectors/planar/evaluate.py)")
    simp = "\n".join(f"- {s}" for s in SIMPLIFIED[name])
    return f"""# {name} model card (simbench)

Source: {PAPERS[name]}; as used on GraspNet data in the AAU handover thesis (§4;
docs/references.md).
Trained by `simbench train {name}` (simbench/detectors/planar/train.py). Every number below is
measured by this run.

| field | value |
|---|---|
| data | `{settings['data_dir']}` (split `train`, complete scenes at training time: {settings['train_views']} steep views) |
| steps | {steps} (batch size {settings['batch_size']}, training window {settings.get('window') or 'whole input'}) |
| optimiser | Adam, constant lr {settings['lr']} |
| seed | {settings['seed']} |
| device | cpu, 1 thread ({platform.processor() or platform.machine()}) |
| parameters | {n_params:,} ({4 * n_params / 1e6:.2f} MB float32) |
| training wall time | {wall_total:.1f} s (sum over all runs/resumes) |
| loss (sum of 4 maps) | {loss_summary(rows)} |
| held-out | {held} |

Per-step losses: `train_log.csv`. Config (`NetConfig`):

```json
{json.dumps(dataclasses.asdict(cfg))}
```

Simplified vs the paper:

{simp}
"""
