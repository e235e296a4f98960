"""Table-4 reports from attempts/episodes DataFrames: markdown, csv, LaTeX, html.

Layout follows Table 4 of the GA-Grasp paper: per track the columns Scene, Objects,
Attempts, Success Rate, Completion Rate and a Total row, plus added columns: the success
rate's Wilson and episode-bootstrap 95 % intervals, completion's Wilson interval over
episodes, and the declutter rate (:mod:`simbench.evaluation.metrics`). After the tables, "Where attempts
went" (:mod:`simbench.evaluation.breakdown`): every outcome's count and the objects lost / pushed in per
track, success by target material on tracks that mix materials, and what each collision hit
first. Percentages carry one decimal everywhere ("82.0%", "100.0%"); a missing value is a
dash. Formats:

- ``md``: a heading per track and a table per track (several runs: column groups prefixed
  with the run label), then the breakdown tables;
- ``csv``: tidy, one row per track × scene including Total, numeric rates as fractions
  (columns :data:`simbench.evaluation.metrics.TABLE_COLUMNS`, the outcome counts ``n_<outcome>``, and
  ``material``: "" on these rows, a material on the per-material Total rows that follow;
  ``run`` first when comparing);
- ``tex``: booktabs; one run puts the tracks side by side under a two-level header like
  the paper; several runs give one section per track with a column group per run; the
  breakdowns follow as tables of their own;
- ``html``: a table per track with a two-level header, then the breakdowns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from html import escape as _esc

import pandas as pd

from simbench.api.records import OUTCOMES
from simbench.evaluation.breakdown import hit_table, material_table, outcome_table
from simbench.evaluation.metrics import TOTAL, scene_table

__all__ = ["FORMATS", "TRACK_TITLES", "PRIVILEGED_LABEL", "SEALED_LABEL", "render_report", "render_comparison",
           "format_pct"]

PRIVILEGED_LABEL = " (privileged: it sees the true object poses and meshes)"
"""Appended to the heading of a run whose detector reads ground truth (the harness ceiling)."""
SEALED_LABEL = " (sealed: the detector ran in its own process and saw only the frame)"
"""Appended to the heading of a run whose detector ran behind the detector protocol."""

FORMATS: tuple[str, ...] = ("md", "csv", "tex", "html")
TRACK_TITLES: dict[str, str] = {
    "transparent": "Transparent object grasping",
    "general": "General object grasping",
}
METRIC_HEADER: tuple[str, ...] = (
    "Objects", "Attempts", "Success Rate", "Wilson 95% CI", "Episode 95% CI", "Completion Rate",
    "Completion 95% CI", "Declutter")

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
        _ci(row["ci_low"], row["ci_high"], style), _ci(row["episode_ci_low"], row["episode_ci_high"], style),
        format_pct(row["completion_rate"], style),
        _ci(row["completion_ci_low"], row["completion_ci_high"], style),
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
    return (f"Detector: {dets}; {trials}; success 95% intervals: Wilson over attempts and a "
            f"bootstrap over episodes (the honest one: attempts of an episode are correlated); "
            f"completion: Wilson over episodes; cleared = every object placed by a grasp.")


# ------------------------------------------------------------------------- breakdowns
Block = tuple[str, list[str], list[list[str]]]  # (heading, column names, rows of cells)
BREAKDOWN_TITLE = "Where attempts went"
_OUTCOME_NOTE = ("attempt rows per outcome (no_grasp and sim_error are not counted attempts); "
                 "objects lost (knocked or dropped out of play) and pushed in (reached the bin "
                 "without a grasp) never count toward completion or declutter; harness failures "
                 "= (ik_failure + sim_error) / attempts in which the robot moved")


def _breakdown_blocks(runs: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]], style: _Style) -> list[Block]:
    several = len(runs) > 1
    lead = ["Run", "Track"] if several else ["Track"]
    outcome_rows, material_rows, hit_rows = [], [], []
    for label, (att, eps) in runs.items():
        first = [label] if several else []
        for r in outcome_table(att, eps).itertuples(index=False):
            d = r._asdict()
            outcome_rows.append(first + [d["track"], *(str(d[o]) for o in OUTCOMES), str(d["lost"]),
                                         str(d["pushed_in"]), format_pct(d["harness_share"], style)])
        for r in material_table(att).itertuples(index=False):
            d = r._asdict()
            material_rows.append(first + [d["track"], d["material"], str(d["attempts"]),
                                          format_pct(d["success_rate"], style),
                                          _ci(d["ci_low"], d["ci_high"], style),
                                          *(str(d[o]) for o in OUTCOMES)])
        for r in hit_table(att).itertuples(index=False):
            hit_rows.append(first + [r.track, r.hit_part or "?", r.hit_thing or "?", str(r.collisions)])
    blocks: list[Block] = [("Outcomes per track", lead + [*OUTCOMES, "objects lost", "pushed in",
                                                          "harness failures"], outcome_rows)]
    if material_rows:
        blocks.append(("Success by target material", lead + ["Material", "Attempts", "Success Rate",
                                                             "Wilson 95% CI", *OUTCOMES], material_rows))
    if hit_rows:
        blocks.append(("Collisions by first contact", lead + ["Robot part", "Hit", "Collisions"], hit_rows))
    return blocks


def _md_blocks(blocks: Sequence[Block]) -> list[str]:
    out = [f"## {BREAKDOWN_TITLE}", "", _OUTCOME_NOTE[0].upper() + _OUTCOME_NOTE[1:] + ".", ""]
    for heading, head, rows in blocks:
        out += [f"### {heading}", "", "| " + " | ".join(head) + " |",
                "|" + "|".join(":--" if not any(c.isdigit() for c in rows[0][i]) else "--:"
                               for i in range(len(head))) + "|" if rows else "|" + "--|" * len(head)]
        out += ["| " + " | ".join(r) + " |" for r in rows] + [""]
    return out


def _html_blocks(blocks: Sequence[Block]) -> list[str]:
    e = _esc
    out = [f"<h2>{e(BREAKDOWN_TITLE)}</h2>", f"<p>{e(_OUTCOME_NOTE)}</p>"]
    for heading, head, rows in blocks:
        out += [f"<h3>{e(heading)}</h3>", "<table>", "<thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in head)
                + "</tr></thead>", "<tbody>"]
        out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
        out += ["</tbody>", "</table>"]
    return out


def _tex_blocks(blocks: Sequence[Block]) -> list[str]:
    out = []
    for heading, head, rows in blocks:
        out += [r"\begin{table}[t]", r"\centering", rf"\caption{{{_tex_escape(heading)}.}}",
                rf"\begin{{tabular}}{{l{'r' * (len(head) - 1)}}}", r"\toprule",
                " & ".join(_tex_escape(h.replace("_", " ")) for h in head) + r" \\", r"\midrule"]
        out += [" & ".join(_tex_escape(c) for c in r) + r" \\" for r in rows]
        out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return out


def _with_blocks(text: str, fmt: str, runs: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]]) -> str:
    blocks = _breakdown_blocks(runs, _PLAIN)  # plain cells: the TeX writer escapes them
    extra = {"md": _md_blocks, "html": _html_blocks, "tex": _tex_blocks}[fmt](blocks)
    return text.rstrip() + "\n\n" + "\n".join(extra).rstrip() + "\n"


def _csv_with_outcomes(table: pd.DataFrame, attempts: pd.DataFrame) -> pd.DataFrame:
    """Scene table + ``n_<outcome>`` counts per row, then per-material Total rows."""
    counts = attempts.groupby(["track", "scene"])["outcome"].value_counts().unstack(fill_value=0)
    counts = counts.reindex(columns=list(OUTCOMES), fill_value=0).add_prefix("n_").reset_index()
    counts["scene"] = counts["scene"].astype(str)
    totals = attempts.groupby("track")["outcome"].value_counts().unstack(fill_value=0)
    totals = totals.reindex(columns=list(OUTCOMES), fill_value=0).add_prefix("n_").reset_index()
    totals["scene"] = TOTAL
    merged = table.merge(pd.concat([counts, totals], ignore_index=True), on=["track", "scene"], how="left")
    merged[[f"n_{o}" for o in OUTCOMES]] = merged[[f"n_{o}" for o in OUTCOMES]].fillna(0).astype(int)
    merged["material"] = ""
    mats = material_table(attempts)
    if len(mats):
        rows = mats.rename(columns={o: f"n_{o}" for o in OUTCOMES}).assign(scene=TOTAL)
        merged = pd.concat([merged, rows[[c for c in rows.columns if c in merged.columns]]], ignore_index=True)
    return merged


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
        return _csv(_csv_with_outcomes(table, attempts))
    by_track = [(t, table[table["track"] == t]) for t in _tracks(table)]
    caption = _caption(attempts, episodes)
    if not by_track:
        return (f"# {title}\n\n" if title and fmt == "md" else "") + "No episodes.\n"
    runs = {"run": (attempts, episodes)}
    if fmt == "tex":
        return _with_blocks(_tex([(None, [(_track_title(t), d) for t, d in by_track])], title, caption),
                            fmt, runs)
    sections = [(_track_title(t), [(t, d)]) for t, d in by_track]
    if fmt == "md":
        return _with_blocks(_md(sections, title, caption, prefix=False), fmt, runs)
    return _with_blocks(_html(sections, title, caption, two_level=False), fmt, runs)


def render_comparison(runs: Mapping[str, tuple[pd.DataFrame, pd.DataFrame]], fmt: str = "md",
                      title: str | None = "Table 4 (simulated): comparison") -> str:
    """Several runs side by side: per track, a column group per run label (dict order)."""
    _check_fmt(fmt)
    tables = {label: scene_table(a, e) for label, (a, e) in runs.items()}
    if fmt == "csv":
        frames = [_csv_with_outcomes(t, runs[label][0]).assign(run=label) for label, t in tables.items()]
        if not frames:
            return ""
        both = pd.concat(frames, ignore_index=True)
        return _csv(both[["run", *[c for c in both.columns if c != "run"]]])
    tracks = list(dict.fromkeys(t for table in tables.values() for t in _tracks(table)))
    sections = [(_track_title(track), [(label, table[table["track"] == track])
                                       for label, table in tables.items()])
                for track in tracks]
    caption = ("Runs: " + ", ".join(tables) + "; success 95% intervals: Wilson over attempts and a "
               "bootstrap over episodes; completion: Wilson over episodes.")
    if not sections:
        return "No episodes.\n"
    if fmt == "md":
        return _with_blocks(_md(sections, title, caption, prefix=True), fmt, runs)
    if fmt == "html":
        return _with_blocks(_html(sections, title, caption, two_level=True), fmt, runs)
    return _with_blocks(_tex(sections, title, caption), fmt, runs)
