"""`uuvtransport regression [--fast] [--update-bounds] [--json FILE] [--out DIR] [-j N] [CASE...]`.

`add_arguments` gives the command line's subparser its options and `run` carries the command out:
`uuvtransport.cli` registers it as a subcommand like any other. `main` is the same command on its
own (`python -m uuvtransport.regression.suite`). Exit status 0 when every figure is within its
bound, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import NoReturn

from uuvtransport import signals
from uuvtransport.config.schema import ScenarioError
from uuvtransport.errors import OutputError, WriteFailed

__all__ = ["DESCRIPTION", "PROG", "add_arguments", "main", "run"]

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


def run(args: argparse.Namespace) -> int:
    """Run the parsed command: the cases, the table on stdout, the results file; the exit status."""
    from uuvtransport.config.outputs import check_out_dir, check_out_file
    from uuvtransport.regression import suite as runner  # its cases_dir: the one a test points elsewhere
    from uuvtransport.regression.cases import installed

    try:
        if args.json is not None:
            check_out_file(args.json, "--json")
        if args.out is not None:
            check_out_dir(args.out, "--out")
        if args.jobs < 1:
            raise ScenarioError("--jobs", "", f"expected at least 1 worker, got {args.jobs}")
        if args.update_bounds and installed(runner.cases_dir()):
            raise ScenarioError(
                runner.cases_dir(),
                "",
                "--update-bounds rewrites the shipped bounds files, and these are in an installed "
                "package; expected a source checkout (run it from the repository)",
            )
        suite = runner.run_suite(
            args.cases or None,
            fast_only=args.fast,
            update_bounds=args.update_bounds,
            out_dir=args.out,
            json_path=args.json,
            jobs=args.jobs,
            quiet=False,
        )
    except ScenarioError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        # a folder that cannot be used is bad input (2); a write that failed midway is not (1)
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, WriteFailed) else 2
    except KeyboardInterrupt as exc:
        print(f"{PROG}: interrupted", file=sys.stderr)
        if isinstance(exc, signals.Interrupted):
            return exc.exit_status
        got = signals.received()
        return signals.exit_status(got if got is not None else signal.SIGINT)
    print(runner.format_table(suite))
    if args.json:
        print(f"wrote {args.json}")
    return 0 if suite.passed else 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # one line, exit 2, like the main command line
        print(f"{PROG}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def main(argv: list[str] | None = None, *, _exiting: bool = False) -> int:
    """The command on its own, on `argv` (default sys.argv[1:]); returns the exit status.

    It holds the one signal policy (`uuvtransport.signals`): SIGINT, SIGTERM or SIGHUP stops it
    with 130, 143 or 129, the runs in flight closed whole, no results or bounds file written.
    """
    with signals.policy(keep_ignoring=_exiting):
        p = _Parser(prog=PROG, description=DESCRIPTION)
        add_arguments(p)
        try:
            args = p.parse_args(argv)
        except SystemExit as exc:  # --help, or a bad argument (already reported in one line)
            return int(exc.code or 0)
        return run(args)
