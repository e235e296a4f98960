"""Figures of a run or of several runs side by side, drawn with matplotlib, as PNG bytes.

Every figure takes ``runs``: run label -> (attempts, episodes) frames (dict order is the
legend order), and draws from the same tables as the Table-4 report, so a bar and the
number printed under it never disagree:

- :func:`success_by_scene`: success per scene and the Total, one panel per track, a bar per
  run, the Wilson 95 % interval over attempts as the error bar;
- :func:`outcome_bars`: where the attempt rows went, as stacked shares per (run, track), and
  per target material on tracks that mix materials;
- :func:`track_totals`: success (Wilson interval over attempts), completion (Wilson interval
  over episodes) and declutter per track and run;
- :func:`timing_distributions`: ``detect_s`` and ``exec_s`` per attempt, box plots on a log
  axis per run;
- :func:`paired_differences`: B − A per track and rate with the paired-bootstrap interval of
  :func:`simbench.evaluation.compare.compare_runs`.

Figures use the non-interactive Agg backend; nothing needs a display.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from simbench.api.records import OUTCOME_COLOURS, OUTCOMES  # noqa: E402
from simbench.evaluation.breakdown import material_table  # noqa: E402
from simbench.evaluation.compare import Comparison  # noqa: E402
from simbench.evaluation.metrics import TOTAL, scene_table  # noqa: E402

__all__ = ["outcome_bars", "paired_differences", "success_by_scene", "timing_distributions", "track_totals"]

Runs = Mapping[str, tuple[pd.DataFrame, pd.DataFrame]]

_RUN_COLOURS = [plt.get_cmap("tab10")(i) for i in range(10)]
DPI = 100


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _png_with_run_legend(fig: Figure, ax: plt.Axes, top: float) -> bytes:
    """The figure with one legend of the runs above its panels (the bars stay uncovered)."""
    fig.tight_layout(rect=(0, 0, 1, top))
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 8), fontsize=9, frameon=False)
    return _png(fig)


def _tracks(runs: Runs) -> list[str]:
    order = ("transparent", "general")
    seen = list(dict.fromkeys(t for _, eps in runs.values() for t in eps["track"].unique()))
    return sorted(seen, key=lambda t: (order.index(t), "") if t in order else (len(order), str(t)))


def _grouped_bars(ax: plt.Axes, labels: list[str], values: list[np.ndarray], errors: list[np.ndarray] | None,
                  names: list[str]) -> None:
    """Bars per category (``labels``), one per series, with optional (2, n) error arrays."""
    n = max(len(values), 1)
    width = 0.8 / n
    x = np.arange(len(labels))
    for i, (vals, name) in enumerate(zip(values, names)):
        err = None if errors is None else errors[i]
        ax.bar(x + (i - (n - 1) / 2) * width, vals, width, yerr=err, capsize=2, label=name,
               color=_RUN_COLOURS[i % len(_RUN_COLOURS)], error_kw={"elinewidth": 0.8})
    ax.set_xticks(x, labels)


def _err(lo: pd.Series, hi: pd.Series, rate: pd.Series) -> np.ndarray:
    """Asymmetric error bars (percent) from an interval; NaN (no interval) draws none."""
    return np.nan_to_num(np.vstack([(rate - lo).to_numpy(float), (hi - rate).to_numpy(float)]) * 100)


def success_by_scene(runs: Runs) -> bytes:
    tracks = _tracks(runs)
    tables = {name: scene_table(a, e) for name, (a, e) in runs.items()}
    fig, axes = plt.subplots(1, max(len(tracks), 1), figsize=(6.2 * max(len(tracks), 1), 3.4), squeeze=False)
    for ax, track in zip(axes[0], tracks):
        scenes = list(dict.fromkeys(s for t in tables.values() for s in t[t["track"] == track]["scene"]))
        scenes = sorted((s for s in scenes if s != TOTAL), key=lambda s: (len(s), s)) + [TOTAL]
        vals, errs = [], []
        for t in tables.values():
            rows = t[t["track"] == track].set_index("scene").reindex(scenes)
            vals.append(rows["success_rate"].to_numpy(float) * 100)
            errs.append(_err(rows["ci_low"], rows["ci_high"], rows["success_rate"]))
        _grouped_bars(ax, scenes, vals, errs, list(tables))
        ax.set_ylim(0, 105)
        ax.set_title(f"{track}: success per scene (Wilson 95 %)")
        ax.set_xlabel("scene")
        ax.set_ylabel("success rate (%)")
        ax.grid(axis="y", alpha=0.3)
    return _png_with_run_legend(fig, axes[0][0], top=0.88)


def _stacked(ax: plt.Axes, rows: list[tuple[str, dict[str, int]]], title: str) -> None:
    labels = [r[0] for r in rows]
    left = np.zeros(len(rows))
    for outcome in OUTCOMES:
        counts = np.array([r[1].get(outcome, 0) for r in rows], dtype=float)
        totals = np.array([max(sum(r[1].values()), 1) for r in rows], dtype=float)
        share = counts / totals * 100
        if share.any():
            ax.barh(labels, share, left=left, color=OUTCOME_COLOURS.get(outcome, "#333333"), label=outcome)
        left += share
    ax.set_xlim(0, 100)
    ax.invert_yaxis()
    ax.set_xlabel("share of attempt rows (%)")
    ax.set_title(title)


def outcome_bars(runs: Runs) -> bytes:
    per_track: list[tuple[str, dict[str, int]]] = []
    per_material: list[tuple[str, dict[str, int]]] = []
    multi = len(runs) > 1
    for name, (att, _) in runs.items():
        for track in _tracks({name: runs[name]}):
            counts = att[att["track"] == track]["outcome"].value_counts().to_dict()
            per_track.append(((f"{name} · " if multi else "") + track, counts))
        mats = material_table(att)
        for _, row in mats.iterrows():
            per_material.append(((f"{name} · " if multi else "") + f"{row['track']} · {row['material']}",
                                 {o: int(row[o]) for o in OUTCOMES}))
    panels = [(per_track, "outcomes per track")] + ([(per_material, "outcomes per target material")]
                                                     if per_material else [])
    height = 0.9 + 0.32 * sum(len(p) for p, _ in panels)
    fig, axes = plt.subplots(len(panels), 1, figsize=(8.5, max(height, 2.2) + 0.6 * (len(panels) - 1)),
                             squeeze=False, constrained_layout=True,
                             gridspec_kw={"height_ratios": [max(len(p), 1) for p, _ in panels]})
    for ax, (rows, title) in zip(axes[:, 0], panels):
        _stacked(ax, rows, title)
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[1:, 0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="center left", fontsize=8, bbox_to_anchor=(1.0, 0.5))
    return _png(fig)


def track_totals(runs: Runs) -> bytes:
    tracks = _tracks(runs)
    totals = {name: scene_table(a, e).query("scene == @TOTAL").set_index("track").reindex(tracks)
              for name, (a, e) in runs.items()}
    panels = (("success (Wilson 95 % over attempts)", "success_rate", "ci_low", "ci_high"),
              ("completion (Wilson 95 % over episodes)", "completion_rate", "completion_ci_low", "completion_ci_high"),
              ("declutter", "declutter_rate", None, None))
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.4), squeeze=False)
    for ax, (title, col, lo, hi) in zip(axes[0], panels):
        vals = [t[col].to_numpy(float) * 100 for t in totals.values()]
        errs = None if lo is None else [_err(t[lo], t[hi], t[col]) for t in totals.values()]
        _grouped_bars(ax, tracks, vals, errs, list(totals))
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 105)
        ax.set_ylabel("%")
        ax.grid(axis="y", alpha=0.3)
    return _png_with_run_legend(fig, axes[0][0], top=0.9)


def timing_distributions(runs: Runs) -> bytes:
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 1.6 + 0.8 * max(len(runs), 1)), squeeze=False)
    for ax, col, what in ((axes[0][0], "detect_s", "detect (s per call)"),
                          (axes[1][0], "exec_s", "execute (s per attempt that moved)")):
        data, names = [], []
        for name, (att, _) in runs.items():
            v = att[col].to_numpy(float) if col in att else np.zeros(0)
            v = v[np.isfinite(v) & (v > 0)]
            if v.size:
                data.append(v)
                names.append(f"{name} (median {np.median(v):.2f} s)")
        if data:
            ax.boxplot(data, orientation="horizontal", tick_labels=names, showfliers=True, flierprops={"markersize": 2})
            ax.set_xscale("log")
        ax.set_title(what)
        ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def paired_differences(comp: Comparison) -> bytes:
    rows = [(f"{t.track} · {name}", d) for t in comp.tracks for name, d in t.rates.items()]
    fig, ax = plt.subplots(figsize=(7.5, 0.8 + 0.32 * max(len(rows), 1)))
    y = np.arange(len(rows))
    diffs = np.array([d.diff for _, d in rows]) * 100
    lo = np.array([d.lo for _, d in rows]) * 100
    hi = np.array([d.hi for _, d in rows]) * 100
    significant = (lo > 0) | (hi < 0)
    colours = ["#d62728" if s and dv < 0 else "#2ca02c" if s else "#1f77b4" for s, dv in zip(significant, diffs)]
    for yi, d, a, b, c in zip(y, diffs, lo, hi, colours):
        if math.isfinite(a) and math.isfinite(b):
            ax.plot([a, b], [yi, yi], color=c, lw=2)
        ax.plot([d], [yi], "o", color=c)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(y, [r[0] for r in rows])
    ax.invert_yaxis()
    ax.set_xlabel(f"{comp.paired.label_b} − {comp.paired.label_a} (percentage points)")
    ax.set_title(f"paired difference, {comp.level:.0%} paired-bootstrap intervals "
                 f"({len(comp.paired.table)} episodes on the same seeds)")
    ax.grid(axis="x", alpha=0.3)
    return _png(fig)
