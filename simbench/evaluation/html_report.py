"""``report.html``: one self-contained page per run, or for several runs side by side.

The page holds the Table-4 blocks and the "where attempts went" tables of
:mod:`simbench.evaluation.report` (its html format), then the figures of
:mod:`simbench.evaluation.plots`, embedded as PNG data URIs: it needs no network and no other
file, so it opens from disk, travels as a CI artifact and renders the same everywhere.

With several runs, each run after the first that pairs with it (same suite configuration
and seeds, :func:`simbench.evaluation.compare.pair_runs`) adds a paired-difference figure
against the first.

The failure gallery shows, per run, track and outcome, the first :data:`GALLERY_PER_OUTCOME`
attempts (by scene, trial, attempt) whose thumbnail the run kept
(:mod:`simbench.harness.thumbnail`): the frame and depth the detector saw, the grasp drawn in
the outcome's colour. Failures come first, successes last.

A load handler records how many images decoded in ``<body data-images="OK/TOTAL">``, so a
headless browser can check the page (``tests/evaluation/test_html_report.py``).
"""

from __future__ import annotations

import base64
from collections.abc import Callable, Mapping, Sequence
from html import escape
from pathlib import Path

import pandas as pd

from simbench.api.records import OUTCOMES
from simbench.evaluation import plots
from simbench.evaluation.compare import Comparison
from simbench.evaluation.report import render_comparison, render_report
from simbench.harness.thumbnail import thumbnail_path

__all__ = ["GALLERY_PER_OUTCOME", "render_html_report"]

GALLERY_PER_OUTCOME = 4

Runs = Mapping[str, tuple[pd.DataFrame, pd.DataFrame]]

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1150px;
       color: #222; padding: 0 1em; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.6em 0; } .wide { overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; }
figcaption { font-size: 0.85em; color: #555; max-width: 900px; }
.thumbs { display: flex; flex-wrap: wrap; gap: 8px; } .thumbs figure { margin: 0; }
.thumbs figcaption { font-size: 0.75em; }
"""
_CHECK = """
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute("data-images", ok + "/" + imgs.length);
});
"""

# (heading, figure function, caption)
_FIGURES: tuple[tuple[str, Callable[[Runs], bytes], str], ...] = (
    ("Success per scene", plots.success_by_scene,
     "Success rate per scene and in total, one bar per run; the error bars are Wilson 95 % intervals over "
     "counted attempts (attempts within an episode are correlated, so these are narrower than the episode "
     "bootstrap intervals in the tables)."),
    ("Outcomes", plots.outcome_bars,
     "Share of attempt rows per outcome, per track and, where a track mixes materials, per target material. "
     "Collisions, ik_failure and sim_error are whose failure it was: the detector's grasp, the controller, "
     "the physics."),
    ("Per track", plots.track_totals,
     "Success over counted attempts; completion: episodes in which every object ended in the bin through a "
     "grasp of that episode; declutter: objects placed by a grasp over objects. Objects knocked off or pushed "
     "into the bin count toward neither."),
    ("Time per call", plots.timing_distributions,
     "Wall time of each detect call and of each executed pick-and-place (log scale), on the machine that "
     "ran it."),
)


def _img(data: bytes, alt: str, kind: str = "png") -> str:
    return f'<img alt="{escape(alt)}" src="data:image/{kind};base64,{base64.b64encode(data).decode("ascii")}">'


def _figure(heading: str, png: bytes, caption: str) -> list[str]:
    return [f"<h2>{escape(heading)}</h2>", "<figure>", _img(png, heading),
            f"<figcaption>{escape(caption)}</figcaption>", "</figure>"]


def _gallery(label: str, attempts: pd.DataFrame, run_dir: Path) -> list[str]:
    """Thumbnails per track and outcome (failures first), or nothing when the run kept none."""
    out: list[str] = []
    order = [o for o in OUTCOMES if o != "success"] + ["success"]
    rows = attempts.sort_values(["track", "scene", "trial", "attempt"])
    for track in dict.fromkeys(rows["track"]):
        for outcome in order:
            picked = []
            for r in rows[(rows["track"] == track) & (rows["outcome"] == outcome)].itertuples():
                path = thumbnail_path(run_dir, (str(r.track), int(r.scene), int(r.trial)), int(r.attempt))
                if path.is_file():
                    what = f"scene {r.scene} · trial {r.trial} · attempt {r.attempt}"
                    target = " ".join(x for x in (getattr(r, "target", ""), getattr(r, "material", "")) if x)
                    picked.append(["<figure>", _img(path.read_bytes(), f"{outcome}: {what}", "jpeg"),
                                   f"<figcaption>{escape(what)}" + (f" · {escape(target)}" if target else "")
                                   + "</figcaption>", "</figure>"])
                if len(picked) == GALLERY_PER_OUTCOME:
                    break
            if picked:
                n = int(((rows["track"] == track) & (rows["outcome"] == outcome)).sum())
                out += [f"<h3>{escape(label)} · {escape(str(track))} · {escape(outcome)} "
                        f"({len(picked)} of {n})</h3>", '<div class="thumbs">', *sum(picked, []), "</div>"]
    return out


def render_html_report(runs: Runs, title: str, comparisons: Sequence[Comparison] = (),
                       run_dirs: Mapping[str, Path] | None = None) -> str:
    """The page for ``runs`` (label -> (attempts, episodes)); ``comparisons``: paired B − A figures;
    ``run_dirs``: label -> run directory, whose thumbnails make the gallery."""
    if len(runs) == 1:
        (att, eps), = runs.values()
        tables = render_report(att, eps, "html", title=None)
    else:
        tables = render_comparison(runs, "html", title=None)
    figures: list[str] = []
    if any(len(eps) for _, eps in runs.values()):
        for heading, draw, caption in _FIGURES:
            figures += _figure(heading, draw(runs), caption)
        for comp in comparisons:
            figures += _figure(f"Paired difference: {comp.paired.label_b} vs {comp.paired.label_a}",
                               plots.paired_differences(comp),
                               "B − A per track and rate on the episodes both runs played (same suite and seeds), "
                               f"with {comp.level:.0%} paired-bootstrap intervals over episodes "
                               f"({comp.resamples} resamples); green or red: the interval excludes 0.")
    gallery = [line for label, path in (run_dirs or {}).items() if label in runs
               for line in _gallery(label, runs[label][0], Path(path))]
    if gallery:
        gallery = ["<h2>Failure gallery</h2>",
                   "<p>Each attempt: the wrist frame and the depth the detector saw, the executed grasp drawn "
                   "in its outcome's colour (fingers, palm and approach), the border in that colour.</p>", *gallery]
    # One run: its Table 4 first, as in the paper. Several: the figures first, since a table per
    # run side by side is wider than a page (it scrolls).
    table_block = ['<div class="wide">', tables, "</div>"]
    body = [f"<h1>{escape(title)}</h1>"] + (table_block + figures if len(runs) == 1 else figures + table_block) + gallery
    return "\n".join(["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
                      f"<title>{escape(title)}</title>", f"<style>{_STYLE}</style>",
                      f"<script>{_CHECK}</script>", "</head>", "<body>", *body, "</body>", "</html>"]) + "\n"
