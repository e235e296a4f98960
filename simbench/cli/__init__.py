"""The ``simbench`` command line: :mod:`~simbench.cli.main` (parser, sub-commands),
:mod:`~simbench.cli.dataset` (``dataset generate``, ``eval-ap``), :mod:`~simbench.cli.train`
(``train MODEL``, one per trainable registered detector)."""

from simbench.cli.main import main

__all__ = ["main"]
