"""The remote example runs end to end from a second virtual environment without simbench."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from runner_helpers import EXAMPLES, run, tiny_config, write_suite

import simbench.protocol.wire as wire
from simbench.evaluation.tables import read_attempts


def test_remote_example_from_a_venv_without_simbench(tmp_path: Path) -> None:
    venv = tmp_path / "other-venv"
    # No network, so the new environment cannot pip-install numpy: it gets the base interpreter's
    # numpy by symlink (numpy and its bundled libraries only), and nothing else of simbench's
    # environment, however simbench is installed there (editable, wheel or system-wide).
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    numpy_only = tmp_path / "numpy-only"
    numpy_only.mkdir()
    numpy_home = Path(np.__file__).parent
    for name in ("numpy", "numpy.libs"):
        if (numpy_home.parent / name).exists():
            (numpy_only / name).symlink_to(numpy_home.parent / name)
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "numpy_only.pth").write_text(f"{numpy_only}\n")
    probe = subprocess.run([str(python), "-c", "import numpy, importlib.util as u; "
                            "print(u.find_spec('simbench') is None)"], capture_output=True, text=True, cwd=tmp_path)
    assert probe.returncode == 0 and probe.stdout.strip() == "True", probe.stderr  # numpy yes, simbench no
    detector_dir = tmp_path / "detector"
    detector_dir.mkdir()
    shutil.copy(wire.__file__, detector_dir / "wire.py")  # the one-file client, copied as a user would
    shutil.copy(EXAMPLES / "remote_detector" / "top_down_server.py", detector_dir)
    cfg = tiny_config(write_suite(tmp_path), detector=f"exec:{python} {detector_dir / 'top_down_server.py'}",
                      scenes=1, trials=1)
    result = run(cfg, tmp_path / "run", workers=1)
    att = read_attempts(tmp_path / "run" / "attempts.parquet")
    assert result.finished == 1 and len(att) > 0
    assert "detector_error" not in set(att.outcome), att
    assert set(att.detector) == {"top_down_centre_remote"}
