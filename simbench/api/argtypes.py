"""argparse value types shared by every sub-command: bad numbers are one-line errors."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


def _number(text: str, kind: type, what: str) -> int | float:
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None


def positive_int(text: str) -> int:
    value = int(_number(text, int, "an integer"))
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def nonneg_int(text: str) -> int:
    value = int(_number(text, int, "an integer"))
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def nonneg_float(text: str) -> float:
    value = float(_number(text, float, "a number"))
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text}")
    return value


def positive_float(text: str) -> float:
    value = float(_number(text, float, "a number"))
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def usage_error(message: str) -> int:
    """Print ``simbench: error: MESSAGE`` on stderr; returns the usage exit status 2."""
    print(f"simbench: error: {message}", file=sys.stderr)
    return 2


def train_paths_error(data: Path, out: Path) -> str:
    """Why a ``simbench train`` command cannot use this dataset and output folder ("" if it can)."""
    if not (data / "meta.json").is_file():
        return f"{data} is not a simbench dataset (no meta.json)"
    if out.exists() and not out.is_dir():
        return f"--out {out} is a file, not a folder"
    return ""
