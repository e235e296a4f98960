"""``simbench train MODEL``: one sub-command per trainable built-in detector.

The list comes from the registry (:func:`simbench.api.registry.trainable`): a detector family
that ships training code names its module there, and that module's
``add_train_command(tsub, name)`` adds the sub-parser.
"""

from __future__ import annotations

import importlib
from typing import Any

from simbench.api.registry import trainable

__all__ = ["add_train_commands"]


def add_train_commands(sub: Any) -> None:
    """Add ``train`` and its per-model sub-commands to the main parser's sub-parsers."""
    models = trainable()
    p = sub.add_parser("train", help="train learned detectors on a simbench dataset: "
                                     + ", ".join(f"`train {name}`" for name, _ in models))
    tsub = p.add_subparsers(dest="train_command", required=True, metavar="MODEL", parser_class=type(p))
    for name, module in models:
        importlib.import_module(module).add_train_command(tsub, name)
