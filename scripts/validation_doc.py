"""Rewrite the table in docs/validation.md from a fresh `uuvtransport validate` (both timesteps).

    python scripts/validation_doc.py [--doc docs/validation.md]

Runs every case (`uuvtransport.validation.cases.run_cases`), prints the table and writes it between the
page's `validate` markers; exits 1 if a case fails (the page is still written, showing which).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from doc_block import replace_block

from uuvtransport.validation.cases import run_cases
from uuvtransport.validation.table import to_markdown


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doc", default="docs/validation.md")
    args = ap.parse_args()
    rows, _ = run_cases(fast=False)
    table = to_markdown(rows)
    print(table, end="")
    replace_block(Path(args.doc), "validate", table.rstrip("\n"))
    failed = sum(not r.passed for r in rows)
    print(f"{len(rows) - failed}/{len(rows)} cases passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
