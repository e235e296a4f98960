"""The README's report pictures, from the comparison runs (experiments/make_comparison.sh):

- results/report/comparison.png: success, completion and declutter per track of every detector
  (simbench.evaluation.plots.track_totals), the README's comparison figure;
- results/report/report_screenshot.jpg: the top of `simbench report RUNS... --format html` (all
  runs side by side) as headless Chromium draws it, checked first: every image decoded.

    python experiments/report_figures.py [RUNS_DIR]        (default runs/compare)

Needs Chromium (Debian: apt-get install chromium); it is not a simbench dependency.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2

from simbench.cli import main
from simbench.evaluation import plots
from simbench.evaluation.tables import read_attempts, read_episodes

DETECTORS = ("oracle", "antipodal", "ga_grasp", "ggcnn", "grconvnet", "locnet", "hudr", "monodepth")
OUT = Path("results/report")


def run() -> None:
    runs_dir = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/compare")
    dirs = [runs_dir / d for d in DETECTORS if (runs_dir / d / "episodes.parquet").is_file()]
    OUT.mkdir(parents=True, exist_ok=True)
    runs = {d.name: (read_attempts(d / "attempts.parquet"), read_episodes(d / "episodes.parquet")) for d in dirs}
    (OUT / "comparison.png").write_bytes(plots.track_totals(runs))
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("needs Chromium for the screenshot (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "report.html"
        with open(page, "w") as fh:
            sys.stdout, saved = fh, sys.stdout
            try:
                main(["report", *map(str, dirs), "--format", "html"])
            finally:
                sys.stdout = saved
        flags = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
        dom = subprocess.run([*flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=300).stdout
        ok, total = map(int, re.search(r'data-images="(\d+)/(\d+)"', dom).groups())
        shot = Path(tmp) / "shot.png"
        subprocess.run([*flags, "--window-size=1200,2200", f"--screenshot={shot}", page.as_uri()],
                       capture_output=True, timeout=300, check=True)
        img = cv2.imread(str(shot))
        cv2.imwrite(str(OUT / "report_screenshot.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 62])
        size = page.stat().st_size
    print(f"report of {len(dirs)} runs: {size / 1e6:.1f} MB, {ok}/{total} images decoded in Chromium; "
          f"screenshot {img.shape[1]}x{img.shape[0]}, {(OUT / 'report_screenshot.jpg').stat().st_size / 1e3:.0f} kB; "
          f"comparison figure {(OUT / 'comparison.png').stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    run()
