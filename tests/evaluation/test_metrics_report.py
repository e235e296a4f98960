"""Records <-> parquet, metrics and the Table-4 report, on hand-made data reproducing the
seed paper's Table 4 (one trial per scene, every scene cleared)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from simbench.api.records import ATTEMPT_SCHEMA, EPISODE_SCHEMA, OUTCOMES, AttemptRecord, EpisodeRecord
from simbench.evaluation.breakdown import hit_table, material_table, outcome_table
from simbench.evaluation.metrics import (
    cluster_bootstrap_interval,
    completion_rate,
    declutter_rate,
    drop_gate,
    one_sided_drop_test,
    outcome_counts,
    scene_table,
    success_rate,
    track_totals,
    wilson_interval,
)
from simbench.evaluation.report import render_comparison, render_report
from simbench.evaluation.tables import attempts_frame, episodes_frame, read_attempts, read_episodes, write_parquet

# GA-Grasp (docs/references.md), Table 4: (objects, attempts) per scene; successes = objects (all cleared).
PAPER = {
    "transparent": [(7, 9), (7, 8), (7, 9), (7, 10), (6, 6), (8, 11), (8, 8)],
    "general": [(7, 7), (7, 8), (7, 7), (6, 8), (6, 7), (8, 8), (7, 8)],
}


def paper_records(extra_uncounted: bool = False):
    attempts, episodes = [], []
    for track, scenes in PAPER.items():
        for scene, (objects, n) in enumerate(scenes, start=1):
            outcomes = ["missed"] * (n - objects) + ["success"] * objects
            if extra_uncounted and scene == 1:
                outcomes = ["sim_error", *outcomes, "no_grasp"]
            for i, outcome in enumerate(outcomes):
                attempts.append(AttemptRecord(
                    track=track, scene=scene, trial=0, attempt=i, detector="ga-grasp",
                    object=f"obj{i}", outcome=outcome, success=outcome == "success",
                    score=0.9, width=0.05, n_grasps=10,
                    n_objects_lifted=int(outcome == "success"), detect_s=0.1, exec_s=2.0))
            episodes.append(EpisodeRecord(
                track=track, scene=scene, trial=0, seed=scene, n_objects=objects, attempts=n,
                successes=objects, cleared=True, lost=0, end_reason="cleared", wall_s=30.0))
    return attempts_frame(attempts), episodes_frame(episodes)


@pytest.fixture(scope="module")
def paper():
    return paper_records()


def test_record_validation() -> None:
    with pytest.raises(ValueError, match="outcome 'won'"):
        AttemptRecord("general", 0, 0, 0, "d", "", "won", False)
    with pytest.raises(ValueError, match="contradicts"):
        AttemptRecord("general", 0, 0, 0, "d", "", "missed", True)
    with pytest.raises(ValueError, match="end_reason"):
        EpisodeRecord("general", 0, 0, 0, 5, 3, 2, False, 0, "timeout")
    assert EpisodeRecord("general", 0, 0, 0, 5, 3, 2, False, 0, "max_attempts").placed == 2
    assert OUTCOMES == ("success", "missed", "slipped", "dropped", "unreachable", "collision",
                        "ik_failure", "no_grasp", "detector_error", "sim_error")
    # Strict completion: cleared exactly when every object was placed by a grasp.
    with pytest.raises(ValueError, match="cleared=True contradicts placed 4 of 5 "):
        EpisodeRecord("general", 0, 0, 0, 5, 5, 4, True, 0, "cleared", pushed_in=1)
    with pytest.raises(ValueError, match="exceed n_objects"):
        EpisodeRecord("general", 0, 0, 0, 3, 3, 2, False, 1, "emptied", pushed_in=1)
    with pytest.raises(ValueError, match="hit_part 'elbow'"):
        AttemptRecord("general", 0, 0, 0, "d", "", "collision", False, hit_part="elbow")


def test_frames_schema_and_parquet_roundtrip(tmp_path, paper) -> None:
    att, eps = paper
    assert list(att.columns) == list(ATTEMPT_SCHEMA) and list(eps.columns) == list(EPISODE_SCHEMA)
    assert att["scene"].dtype == np.int64 and att["success"].dtype == bool
    assert att["score"].dtype == np.float64 and att["track"].dtype == object
    write_parquet(att, tmp_path / "attempts.parquet")
    write_parquet(eps, tmp_path / "episodes.parquet")
    pd.testing.assert_frame_equal(read_attempts(tmp_path / "attempts.parquet"), att)
    pd.testing.assert_frame_equal(read_episodes(tmp_path / "episodes.parquet"), eps)
    empty = attempts_frame([])
    assert list(empty.columns) == list(ATTEMPT_SCHEMA) and len(empty) == 0
    assert empty["n_grasps"].dtype == np.int64
    with pytest.raises(ValueError, match="lacks columns: outcome"):
        write_parquet(att.drop(columns="outcome"), tmp_path / "bad.parquet")
        read_attempts(tmp_path / "bad.parquet")


def test_wilson_interval() -> None:
    lo, hi = wilson_interval(50, 61)
    for p in (lo, hi):  # Wilson bounds solve (k/n - p)^2 = z^2 p (1 - p) / n
        assert (50 / 61 - p) ** 2 == pytest.approx(1.96**2 * p * (1 - p) / 61, rel=1e-9)
    assert (round(lo, 4), round(hi, 4)) == (0.7053, 0.8962)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    lo, hi = wilson_interval(5, 10)
    assert lo < 0.5 < hi and abs((0.5 - lo) - (hi - 0.5)) < 1e-12


def test_paper_totals(paper) -> None:
    att, eps = paper
    totals = track_totals(att, eps)
    t, g = totals.loc["transparent"], totals.loc["general"]
    assert (t.objects, t.attempts, t.successes) == (50, 61, 50)
    assert f"{t.success_rate:.1%}" == "82.0%" and t.completion_rate == 1.0
    assert (g.objects, g.attempts, g.successes) == (48, 53, 48)
    assert f"{g.success_rate:.1%}" == "90.6%" and g.declutter_rate == 1.0
    table = scene_table(att, eps)
    assert list(table["track"].unique()) == ["transparent", "general"]
    row = table[(table.track == "transparent") & (table.scene == "6")].iloc[0]
    assert (row.objects, row.attempts, f"{row.success_rate:.1%}") == (8, 11, "72.7%")
    assert success_rate(att) == pytest.approx(98 / 114)
    assert completion_rate(eps) == 1.0 and declutter_rate(eps) == 1.0


def test_uncounted_outcomes_do_not_change_rates() -> None:
    att, eps = paper_records(extra_uncounted=True)
    t = track_totals(att, eps).loc["transparent"]
    assert (t.attempts, t.successes) == (61, 50)
    counts = outcome_counts(att)
    assert counts.loc["transparent", "no_grasp"] == 1 and counts.loc["general", "sim_error"] == 1
    assert counts.loc["transparent", "missed"] == 11 and counts.loc["general", "slipped"] == 0


def test_trials_pool_and_completion() -> None:
    att = attempts_frame([
        AttemptRecord("general", 0, tr, i, "d", "", o, o == "success")
        for tr, outs in enumerate([["success", "success"], ["success", "slipped", "dropped"]])
        for i, o in enumerate(outs)])
    eps = episodes_frame([
        EpisodeRecord("general", 0, 0, 1, 2, 2, 2, True, 0, "cleared"),
        EpisodeRecord("general", 0, 1, 2, 2, 3, 1, False, 1, "max_attempts", placed=1)])
    row = scene_table(att, eps).iloc[0]
    assert (row.episodes, row.objects, row.attempts, row.successes) == (2, 2, 5, 3)
    assert row.completion_rate == 0.5 and row.declutter_rate == 0.75 and row.lost == 1


def test_drop_test() -> None:
    assert one_sided_drop_test(50, 61, 50, 61) > 0.5
    assert one_sided_drop_test(30, 61, 55, 61) < 1e-4
    assert one_sided_drop_test(61, 61, 30, 61) == pytest.approx(1.0)  # improvement: no alarm
    assert one_sided_drop_test(0, 0, 5, 10) == 1.0
    gate = drop_gate(30, 61, 55, 61, alpha=0.05)
    assert gate.failed and "significantly below" in gate.reason and "\n" not in gate.reason
    assert not drop_gate(49, 61, 50, 61).failed


def test_markdown_report_layout(paper) -> None:
    md = render_report(*paper, fmt="md", title="Table 4")
    assert md.startswith("# Table 4\n")
    assert "## Transparent object grasping" in md and "## General object grasping" in md
    assert md.index("Transparent") < md.index("General")
    assert ("| Scene | Objects | Attempts | Success Rate | Wilson 95% CI | Episode 95% CI | "
            "Completion Rate | Completion 95% CI | Declutter |" in md)
    assert "| 1 | 7 | 9 | 77.8% | " in md
    # One episode per scene: no cluster interval per scene; the Total pools 7 episodes.
    assert "| 1 | 7 | 9 | 77.8% | 45.3–93.7% | – | 100.0% | 20.7–100.0% | 100.0% |" in md
    assert "| Total | 50 | 61 | 82.0% | 70.5–89.6% | " in md
    assert "% | 100.0% | 64.6–100.0% | 100.0% |" in md  # completion 7/7, Wilson over episodes
    assert "## Where attempts went" in md and "| transparent | 50 | 11 | 0 |" in md
    assert "| Total | 48 | 53 | 90.6% |" in md
    assert "Detector: ga-grasp; 1 trial per scene" in md


def test_csv_is_tidy(paper) -> None:
    from io import StringIO

    df = pd.read_csv(StringIO(render_report(*paper, fmt="csv")))
    assert len(df) == 2 * (7 + 1)  # no per-material rows: these attempts name no material
    totals = df[df.scene == "Total"]
    assert totals["n_missed"].sum() == 11 + 5 and totals["n_success"].sum() == 98
    total = df[(df.track == "transparent") & (df.scene == "Total")].iloc[0]
    assert (total.objects, total.attempts) == (50, 61)
    assert total.success_rate == pytest.approx(50 / 61, abs=1e-6)


def test_tex_side_by_side(paper) -> None:
    tex = render_report(*paper, fmt="tex", title="Real-to-sim Table 4")
    assert r"\toprule" in tex and r"\bottomrule" in tex and r"\cmidrule(lr){2-9}" in tex
    assert (r"\multicolumn{8}{c}{Transparent object grasping} & "
            r"\multicolumn{8}{c}{General object grasping} \\") in tex
    assert r"Total & 50 & 61 & 82.0\% & 70.5--89.6\% & " in tex
    assert r"\begin{tabular}{l" + "r" * 16 + "}" in tex
    assert r"\caption{Outcomes per track.}" in tex


def test_html_and_bad_format(paper) -> None:
    out = render_report(*paper, fmt="html")
    assert out.count("<table>") == 3 and "<td>82.0%</td>" in out  # two tracks + outcomes
    with pytest.raises(ValueError, match="unknown report format"):
        render_report(*paper, fmt="pdf")


def test_comparison(paper) -> None:
    att, eps = paper
    worse = att.copy()
    worse.loc[worse.index[:5], ["outcome", "success"]] = ["missed", False]
    runs = {"baseline": paper, "candidate": (worse, eps)}
    md = render_comparison(runs, fmt="md")
    assert "| Scene | baseline Objects |" in md and "candidate Success Rate" in md
    tex = render_comparison(runs, fmt="tex")
    assert r"\multicolumn{8}{c}{baseline} & \multicolumn{8}{c}{candidate}" in tex
    assert r"\textit{Transparent object grasping}" in tex
    csv = render_comparison(runs, fmt="csv")
    assert csv.splitlines()[0].startswith("run,track,scene,")
    html = render_comparison(runs, fmt="html")
    assert 'colspan="8">candidate' in html
    assert "| candidate | transparent | 47 | 14 |" in md  # outcome rows per run


def test_empty_run() -> None:
    att, eps = attempts_frame([]), episodes_frame([])
    assert "No episodes." in render_report(att, eps, fmt="md")
    assert render_report(att, eps, fmt="csv").startswith("track,scene,")


def test_cluster_interval_is_wider_when_episodes_differ() -> None:
    # 20 episodes of 10 attempts: same pooled rate 0.5, either every episode at 0.5 or half
    # the episodes all-success and half all-failure (perfectly correlated attempts).
    n = np.full(20, 10)
    even, split = np.full(20, 5), np.array([10] * 10 + [0] * 10)
    lo_e, hi_e = cluster_bootstrap_interval(even, n)
    lo_s, hi_s = cluster_bootstrap_interval(split, n)
    w_lo, w_hi = wilson_interval(100, 200)
    assert hi_e - lo_e < 1e-9  # no between-episode spread
    assert (hi_s - lo_s) > 2.5 * (w_hi - w_lo)  # about sqrt(10) wider than Wilson's
    assert lo_s < 0.5 < hi_s
    assert cluster_bootstrap_interval(split, n, seed="x") == cluster_bootstrap_interval(split, n, seed="x")
    assert all(math.isnan(v) for v in cluster_bootstrap_interval(split[:4], n[:4]))  # < 5 episodes
    assert all(math.isnan(v) for v in cluster_bootstrap_interval(np.zeros(6), np.zeros(6)))


def test_breakdowns_count_outcomes_materials_and_hits() -> None:
    rows = [("success", "general", "", ""), ("success", "glossy", "", ""),
            ("collision", "glossy", "fingertip", "target"), ("collision", "general", "camera", "table"),
            ("collision", "general", "fingertip", "target"), ("ik_failure", "general", "", ""),
            ("no_grasp", "", "", "")]
    att = attempts_frame([AttemptRecord("general", 1, 0, i, "d", "", o, o == "success", material=m,
                                        hit_part=p, hit_thing=t) for i, (o, m, p, t) in enumerate(rows)])
    eps = episodes_frame([EpisodeRecord("general", 1, 0, 0, 4, 6, 2, False, 1, "no_grasp", placed=2,
                                        pushed_in=1)])
    out = outcome_table(att, eps).iloc[0]
    assert (out.success, out.collision, out.ik_failure, out.no_grasp, out.lost, out.pushed_in) == (2, 3, 1, 1, 1, 1)
    assert out.harness_share == pytest.approx(1 / 6)  # ik_failure over the 6 executed attempts
    mats = material_table(att).set_index("material")
    assert mats.loc["general", "attempts"] == 4 and mats.loc["general", "successes"] == 1
    assert mats.loc["glossy", "success_rate"] == 0.5
    hits = hit_table(att)
    assert hits.iloc[0].tolist() == ["general", "fingertip", "target", 2]
    md = render_report(att, eps, fmt="md")
    assert "### Success by target material" in md and "### Collisions by first contact" in md
    assert "| general | fingertip | target | 2 |" in md
    # A track of one material gets no material table.
    one = att[att.material != "glossy"]
    assert material_table(one).empty


def test_report_command_labels_a_privileged_run(tmp_path, paper, capsys) -> None:
    import json

    from simbench.cli import main

    for name, privileged in (("oracle-run", True), ("plain-run", False)):
        d = tmp_path / name
        d.mkdir()
        write_parquet(paper[0], d / "attempts.parquet")
        write_parquet(paper[1], d / "episodes.parquet")
        (d / "manifest.json").write_text(json.dumps({"detector_info": {"needs_privileged": privileged}}))
    assert main(["report", str(tmp_path / "oracle-run")]) == 0
    assert capsys.readouterr().out.startswith("# simbench — oracle-run (privileged: it sees the true object")
    assert main(["report", str(tmp_path / "plain-run")]) == 0
    assert "privileged" not in capsys.readouterr().out.splitlines()[0]
    assert main(["report", str(tmp_path / "oracle-run"), str(tmp_path / "plain-run")]) == 0
    assert "oracle-run (privileged)" in capsys.readouterr().out
