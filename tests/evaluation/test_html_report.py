"""report.html: one self-contained page (tables, figures, paired differences), checked by decoding every
image, and in a real headless browser where Chromium is installed."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from runner_helpers import reference_run

from simbench.cli import main
from simbench.evaluation.html_report import GALLERY_PER_OUTCOME, render_html_report
from simbench.evaluation.tables import read_attempts, read_episodes

IMG = re.compile(r'<img alt="([^"]*)" src="data:image/(?:png|jpeg);base64,([A-Za-z0-9+/=]+)">')
FIGURES = {"Success per scene", "Outcomes", "Per track", "Time per call"}
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _decoded(html: str) -> dict[str, np.ndarray]:
    """Every embedded image, decoded (a PNG that does not decode fails here)."""
    out = {}
    for alt, data in IMG.findall(html):
        img = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
        assert img is not None and img.shape[0] > 50 and img.shape[1] > 50, alt
        assert img.std() > 5, f"{alt} is blank"
        out[alt] = img
    return out


def test_the_run_writes_a_self_contained_page_with_tables_and_figures() -> None:
    html = (reference_run() / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<table>" in html and "General object grasping" in html
    images = _decoded(html)
    assert FIGURES <= set(images)
    assert html.count("<img") == len(images)  # every image is embedded ...
    assert not re.search(r'(src|href)="(?!data:)', html)  # ... and nothing is fetched from anywhere


def test_runs_that_pair_add_a_paired_difference_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ref = reference_run()
    again = tmp_path / "again"
    shutil.copytree(ref, again)
    capsys.readouterr()
    assert main(["report", str(ref), str(again), "--format", "html"]) == 0
    images = _decoded(capsys.readouterr().out)
    paired = [k for k in images if k.startswith("Paired difference")]
    assert len(paired) == 1 and FIGURES <= set(images)


def test_a_page_over_no_episodes_has_no_figures() -> None:
    ref = reference_run()
    att, eps = read_attempts(ref / "attempts.parquet"), read_episodes(ref / "episodes.parquet")
    html = render_html_report({"empty": (att.iloc[:0], eps.iloc[:0])}, "nothing")
    assert "No episodes." in html and "<img" not in html


@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (Debian: apt-get install chromium)")
def test_headless_chromium_decodes_every_image_and_the_page_is_not_blank(tmp_path: Path) -> None:
    page = tmp_path / "report.html"
    shutil.copy(reference_run() / "report.html", page)
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    dom = subprocess.run([*flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120).stdout
    ok, total = map(int, re.search(r'data-images="(\d+)/(\d+)"', dom).groups())  # set by the page's load handler
    assert ok == total == page.read_text().count("<img") > len(FIGURES)
    shot = tmp_path / "shot.png"
    subprocess.run([*flags, "--window-size=1200,1600", f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120, check=True)
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (1600, 1200)
    assert (img < 128).mean() > 0.01 and img.std() > 20  # text, tables and figures, not a blank page


def test_the_gallery_shows_the_runs_thumbnails_per_track_and_outcome() -> None:
    ref = reference_run()
    att = read_attempts(ref / "attempts.parquet")
    thumbs = sorted((ref / "thumbnails").glob("*.jpg"))
    assert len(thumbs) == len(att)  # one per attempt row
    html = (ref / "report.html").read_text()
    shown = {k for k in _decoded(html) if k not in FIGURES}
    for (track, outcome), rows in att.groupby(["track", "outcome"]):
        n = min(len(rows), GALLERY_PER_OUTCOME)
        assert f"· {track} · {outcome} ({n} of {len(rows)})" in html
        assert sum(k.startswith(f"{outcome}: ") for k in shown) >= n
