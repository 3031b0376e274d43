"""`uuvtransport regression [--fast] [--update-bounds] [--json FILE] [--out DIR] [-j N] [CASE...]`: its
command line.

`add_arguments` gives the command line's subparser its options (`uuvtransport.cli` registers it as a
subcommand like any other) and `Parser` is its parser on its own; `regression.suite.run` carries the
parsed command out and `regression.suite.main` is the whole command (`python -m
uuvtransport.regression.suite`). Light on purpose: the command line imports it to build its parser.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

__all__ = ["DESCRIPTION", "PROG", "Parser", "add_arguments"]

PROG = "uuvtransport regression"
DESCRIPTION = "Run the cable-tension regression cases and compare each figure with its bound."


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options on its (sub)parser."""
    p.add_argument("cases", nargs="*", metavar="CASE", help="cases to run (default: all)")
    p.add_argument("--fast", action="store_true", help="only the cases marked fast")
    p.add_argument("--update-bounds", action="store_true", help="re-measure and rewrite the bounds files")
    p.add_argument(
        "--json",
        default="runs/regression/results.json",
        metavar="FILE",
        help="write the results there (default runs/regression/results.json)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="keep each case's run in DIR/CASE/")
    p.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # one line, exit 2, like the main command line
        print(f"{PROG}: error: {message}", file=sys.stderr)
        raise SystemExit(2)
