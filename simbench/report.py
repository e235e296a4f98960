"""Table-4 reports from attempts/episodes DataFrames: markdown, csv, LaTeX, html.

Layout follows Table 4 of seed 000: per track the columns Scene, Objects, Attempts, Success
Rate, Completion Rate and a Total row, plus two added columns, the Wilson 95 % interval of
the success rate and the declutter rate. Percentages carry one decimal everywhere
("82.0%", "100.0%"); a missing value is a dash. Formats:

- ``md``: a heading per track and a table per track (several runs: column groups prefixed
  with the run label);
- ``csv``: tidy, one row per track × scene including Total, numeric rates as fractions
  (columns :data:`simbench.metrics.TABLE_COLUMNS`, plus ``run`` first when comparing);
- ``tex``: booktabs; one run puts the tracks side by side under a two-level header like
  the seed; several runs give one section per track with a column group per run;
- ``html``: a table per track with a two-level header.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from html import escape as _esc

import pandas as pd

from simbench.metrics import TOTAL, scene_table

__all__ = ["FORMATS", "TRACK_TITLES", "render_report", "render_comparison", "format_pct"]

FORMATS: tuple[str, ...] = ("md", "csv", "tex", "html")
TRACK_TITLES: dict[str, str] = {
    "transparent": "Transparent object grasping",
    "general": "General object grasping",
}
METRIC_HEADER: tuple[str, ...] = (
    "Objects", "Attempts", "Success Rate", "95% CI", "Completion Rate", "Declutter")

Group = tuple[str, pd.DataFrame]  # (column-group label, scene_table rows of one track)


@dataclass(frozen=True)
class _Style:
    pct: str = "%"
    dash: str = "–"


_PLAIN = _Style()
_TEX = _Style(pct=r"\%", dash="--")


def format_pct(x: float, style: _Style = _PLAIN) -> str:
    """``0.8197 -> "82.0%"``; NaN gives a dash."""
    return style.dash if pd.isna(x) else f"{100.0 * x:.1f}{style.pct}"


def _ci(lo: float, hi: float, style: _Style) -> str:
    if pd.isna(lo) or pd.isna(hi):
        return style.dash
    return f"{100.0 * lo:.1f}{style.dash}{100.0 * hi:.1f}{style.pct}"


def _cells(row: pd.Series, style: _Style) -> list[str]:
    return [
        str(int(row["objects"])), str(int(row["attempts"])), format_pct(row["success_rate"], style),
        _ci(row["ci_low"], row["ci_high"], style), format_pct(row["completion_rate"], style),
        format_pct(row["declutter_rate"], style),
    ]


def _scene_key(label: str) -> tuple[int, float, str]:
    if label == TOTAL:
        return (2, 0.0, "")
    try:
        return (0, float(label), "")
    except ValueError:
        return (1, 0.0, label)


def _grid(groups: Sequence[Group], style: _Style) -> list[tuple[str, list[str]]]:
    """Rows ``(scene label, cells of every group)``, scenes in order, Total last."""
    labels = sorted({s for _, t in groups for s in t["scene"]}, key=_scene_key)
    rows = []
    for label in labels:
        cells: list[str] = []
        for _, table in groups:
            hit = table[table["scene"] == label]
            cells += _cells(hit.iloc[0], style) if len(hit) else [style.dash] * len(METRIC_HEADER)
        rows.append((label, cells))
    return rows


def _track_title(track: str) -> str:
    return TRACK_TITLES.get(track, f"{track.capitalize()} object grasping")


def _tracks(table: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(table["track"]))  # scene_table already orders the tracks


def _caption(attempts: pd.DataFrame, episodes: pd.DataFrame) -> str:
    dets = ", ".join(sorted(map(str, attempts["detector"].unique()))) or "unknown"
    per_scene = episodes.groupby(["track", "scene"]).size()
    if per_scene.empty:
        trials = "no episodes"
    elif per_scene.min() == per_scene.max():
        trials = f"{per_scene.min()} trial{'s' if per_scene.min() != 1 else ''} per scene"
    else:
        trials = f"{per_scene.min()}–{per_scene.max()} trials per scene"
    return f"Detector: {dets}; {trials}; 95% CI: Wilson interval of the success rate."


# ------------------------------------------------------------------------- markdown
def _md_table(groups: Sequence[Group], prefix: bool) -> list[str]:
    head = ["Scene"] + [f"{g} {h}" if prefix else h for g, _ in groups for h in METRIC_HEADER]
    lines = ["| " + " | ".join(head) + " |", "|:--" + "|--:" * (len(head) - 1) + "|"]
    lines += ["| " + " | ".join([s] + c) + " |" for s, c in _grid(groups, _PLAIN)]
    return lines


def _md(sections: Sequence[tuple[str, Sequence[Group]]], title: str | None, caption: str,
        prefix: bool) -> str:
    out = [f"# {title}", ""] if title else []
    out += [caption, ""] if caption else []
    for heading, groups in sections:
        out += [f"## {heading}", "", *_md_table(groups, prefix), ""]
    return "\n".join(out).rstrip() + "\n"


# ------------------------------------------------------------------------- html
def _html_table(groups: Sequence[Group], two_level: bool) -> list[str]:
    e = _esc
    out = ["<table>", "<thead>"]
    if two_level:
        out.append("<tr><th></th>" + "".join(
            f'<th colspan="{len(METRIC_HEADER)}">{e(g)}</th>' for g, _ in groups) + "</tr>")
    out.append("<tr><th>Scene</th>" + "".join(
        f"<th>{e(h)}</th>" for _ in groups for h in METRIC_HEADER) + "</tr>")
    out += ["</thead>", "<tbody>"]
    out += ["<tr>" + "".join(f"<td>{e(x)}</td>" for x in [s, *c]) + "</tr>"
            for s, c in _grid(groups, _PLAIN)]
    return out + ["</tbody>", "</table>"]


def _html(sections: Sequence[tuple[str, Sequence[Group]]], title: str | None, caption: str,
          two_level: bool) -> str:
    e = _esc
    out = [f"<h1>{e(title)}</h1>"] if title else []
    out += [f"<p>{e(caption)}</p>"] if caption else []
    for heading, groups in sections:
        out += [f"<h2>{e(heading)}</h2>", *_html_table(groups, two_level)]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------- LaTeX
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#",
                "$": r"\$", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}", "–": "--"}


def _tex_escape(s: str) -> str:
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in s)


def _tex_block(groups: Sequence[Group]) -> list[str]:
    m = len(METRIC_HEADER)
    heads = " & ".join(rf"\multicolumn{{{m}}}{{c}}{{{_tex_escape(g)}}}" for g, _ in groups)
    rules = " ".join(rf"\cmidrule(lr){{{2 + i * m}-{1 + (i + 1) * m}}}" for i in range(len(groups)))
    names = " & ".join(_tex_escape(h) for _ in groups for h in METRIC_HEADER)
    out = [rf" & {heads} \\", rules, rf"Scene & {names} \\", r"\midrule"]
    for scene, cells in _grid(groups, _TEX):
        if scene == TOTAL:
            out.append(r"\midrule")
        out.append(" & ".join([_tex_escape(scene), *cells]) + r" \\")
    return out


def _tex(sections: Sequence[tuple[str | None, Sequence[Group]]], title: str | None,
         caption: str) -> str:
    width = max(len(g) for _, g in sections) * len(METRIC_HEADER)
    cap = ". ".join(x.rstrip(".") for x in (title, caption) if x)
    out = [r"\begin{table}[t]", r"\centering"]
    out += [rf"\caption{{{_tex_escape(cap)}.}}"] if cap else []
    out += [rf"\begin{{tabular}}{{l{'r' * width}}}", r"\toprule"]
    for i, (heading, groups) in enumerate(sections):
        if i:
            out.append(r"\midrule")
        if heading:
            out.append(rf"\multicolumn{{{width + 1}}}{{l}}{{\textit{{{_tex_escape(heading)}}}}} \\")
        out += _tex_block(groups)
    out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------- public
def _check_fmt(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ValueError(f"unknown report format {fmt!r}; use one of {', '.join(FORMATS)}")


def _csv(table: pd.DataFrame) -> str:
    return table.to_csv(index=False, float_format="%.6g", lineterminator="\n")


def render_report(attempts: pd.DataFrame, episodes: pd.DataFrame, fmt: str = "md",
                  title: str | None = "Table 4 (simulated)") -> str:
    """One run's Table 4 in ``fmt`` (md, csv, tex, html); see the module docstring."""
    _check_fmt(fmt)
    table = scene_table(attempts, episodes)
    if fmt == "csv":
        return _csv(table)
    by_track = [(t, table[table["track"] == t]) for t in _tracks(table)]
    caption = _caption(attempts, episodes)
    if not by_track:
        return (f"# {title}\n\n" if title and fmt == "md" else "") + "No episodes.\n"
    if fmt == "tex":
        return _tex([(None, [(_track_title(t), d) for t, d in by_track])], title, caption)
    sections = [(_track_title(t), [(t, d)]) for t, d in by_track]
    if fmt == "md":
        return _md(sections, title, caption, prefix=False)
    return _html(sections, title, caption, two_level=False)


def render_comparison(runs: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]], fmt: str = "md",
                      title: str | None = "Table 4 (simulated): comparison") -> str:
    """Several runs side by side: per track, a column group per run label (dict order)."""
    _check_fmt(fmt)
    tables = {label: scene_table(a, e) for label, (a, e) in runs.items()}
    if fmt == "csv":
        frames = [t.assign(run=label) for label, t in tables.items()]
        if not frames:
            return ""
        both = pd.concat(frames, ignore_index=True)
        return _csv(both[["run", *[c for c in both.columns if c != "run"]]])
    tracks = list(dict.fromkeys(t for table in tables.values() for t in _tracks(table)))
    sections = [(_track_title(track), [(label, table[table["track"] == track])
                                       for label, table in tables.items()])
                for track in tracks]
    caption = "Runs: " + ", ".join(tables) + "; 95% CI: Wilson interval of the success rate."
    if not sections:
        return "No episodes.\n"
    if fmt == "md":
        return _md(sections, title, caption, prefix=True)
    if fmt == "html":
        return _html(sections, title, caption, two_level=True)
    return _tex(sections, title, caption)
