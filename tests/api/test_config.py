"""Typed detector options: NAME[key=value] fills a frozen Config, or fails in one line."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import pytest

from simbench.api.config import DetectorConfigError, build_config, config_dict, option, resolve_config


@dataclass(frozen=True)
class Inner:
    k: int = option(3, "an int")


@dataclass(frozen=True)
class Outer:
    n: int = option(1, "an int")
    x: float = option(0.5, "a float")
    name: str | None = option(None, "a name")
    sizes: tuple[float, ...] = option((1.0,), "sizes")
    flag: bool = option(True, "a flag")
    inner: Inner = option(Inner(), "nested")


def test_fills_and_coerces() -> None:
    c = build_config(Outer, {"n": 4, "x": 2, "sizes": [0.1, 2], "inner.k": 7, "name": "a"})
    assert c == Outer(n=4, x=2.0, name="a", sizes=(0.1, 2.0), flag=True, inner=Inner(k=7))
    assert isinstance(c.x, float) and c.sizes == (0.1, 2.0)
    assert build_config(Outer, {}) == Outer()
    assert resolve_config(Outer, Outer(n=9), {"x": 1.5}) == Outer(n=9, x=1.5)
    assert config_dict(c) == {"n": 4, "x": 2.0, "name": "a", "sizes": [0.1, 2.0], "flag": True, "inner": {"k": 7}}
    # Booleans as a shell user types them (NAME[flag=false]) as well as Python's spelling.
    assert build_config(Outer, {"flag": "false"}).flag is False
    assert build_config(Outer, {"flag": "TRUE"}).flag is True


@pytest.mark.parametrize("options, message", [
    ({"m": 1}, "unknown option 'm'; allowed: n, x, name, sizes, flag, inner"),
    ({"n": 1.5}, "option 'n' must be int, got 1.5"),
    ({"n": True}, "option 'n' must be int, got True"),
    ({"flag": 1}, "option 'flag' must be bool, got 1"),
    ({"flag": "yes"}, "option 'flag' must be bool, got 'yes'"),
    ({"sizes": 3}, r"option 'sizes' must be tuple\[float, ...\], got 3"),
    ({"inner.j": 1}, "unknown option 'j'; allowed: k"),
    ({"x.y": 1}, "option 'x' has no fields"),
])
def test_bad_options_are_one_line_errors(options: dict, message: str) -> None:
    with pytest.raises(DetectorConfigError, match=message):
        build_config(Outer, options, "demo")


def test_cli_rejects_a_bad_option_with_exit_2(tmp_path) -> None:
    r = subprocess.run([sys.executable, "-m", "simbench", "run", "--detector", "antipodal[n_seed=5]",
                        "--scenes", "1", "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "simbench: error: antipodal: unknown option 'n_seed'; allowed: n_seeds, n_angles, "
        "n_tilted_angles, tilts_deg, n_azimuths, pad_depths, mu, voxel, neighbours, top_k, seed, geometry"]
    assert not (tmp_path / "run").exists()
