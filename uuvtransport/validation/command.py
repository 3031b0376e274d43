"""`uuvtransport validate [--fast] [--crosscheck] [--json FILE] [--md FILE]`: run the cases, print the
table, write the reports."""

from __future__ import annotations

import numpy as np

from uuvtransport.io import safe
from uuvtransport.validation.cases import run_cases
from uuvtransport.validation.table import to_json, to_markdown

__all__ = ["main"]


def main(
    fast: bool = False, json_path: str | None = None, md_path: str | None = None, crosscheck: bool = False
) -> int:
    """Run, print the table, write the reports; 0 when every case passes, else 1. `crosscheck`: the
    cross-checks against MoorDyn and Capytaine (`validation.crosscheck`, the optional extra) join
    the table."""
    rows, terms = run_cases(fast=fast)
    if crosscheck:
        from uuvtransport.validation import crosscheck as other_codes  # the optional extra's codes

        rows += other_codes.run_cases(fast=fast)
    table = to_markdown(rows)
    print(table, end="")
    np.set_printoptions(precision=4, suppress=True)
    print(f"added mass [x, y, z kg; roll, pitch, yaw kg·m²]: hull {np.array(terms['hull'])}, "
          f"payload {np.array(terms['payload'])}")  # fmt: skip
    # atomically (io.safe): a report is whole or the earlier one stays
    if json_path is not None:
        safe.write_text(json_path, to_json(rows, terms))
    if md_path is not None:
        safe.write_text(md_path, table)
    failed = [r for r in rows if not r.passed]
    print(f"{len(rows) - len(failed)}/{len(rows)} cases passed")
    return 0 if not failed else 1
