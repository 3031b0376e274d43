"""Rewrite the cross-check tables in docs/validation.md from a fresh `uuvtransport validate --crosscheck`.

    .venv/bin/pip install '.[crosscheck]' -c constraints.txt
    .venv/bin/python scripts/crosscheck_doc.py [--doc docs/validation.md]

Runs every cross-check row (`uuvtransport.validation.crosscheck.run_cases`: MoorDyn runs of a few minutes on
2 cores), writes the table between the page's `crosscheck` markers and the Capytaine meshes' trend
(from uuvtransport/data/capytaine_added_mass.json) between its `capytaine-meshes` markers; exits 1 if a
row fails (the page is still written, showing which).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from doc_block import replace_block

from uuvtransport.reference.hydro import added_mass
from uuvtransport.validation.crosscheck import capytaine_data, extrapolated, run_cases
from uuvtransport.validation.table import to_markdown

_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def meshes_table() -> str:
    """Each body's Capytaine added mass per mesh, the extrapolation and Lamb's, with the error."""
    data = capytaine_data()
    out = [
        "| body | term | "
        + " | ".join(f"{m['panels']} panels" for m in data["bodies"]["hull"]["meshes"])
        + " | extrapolated | Lamb (the project's) |",
        "|---|---|" + "---|" * (len(data["bodies"]["hull"]["meshes"]) + 2),
    ]
    for kind, body in data["bodies"].items():
        lamb = added_mass(np.asarray(body["semi_axes_m"]), data["rho_kg_m3"])
        ext = extrapolated(body["meshes"])
        for k, axis in enumerate(_AXES):
            if abs(lamb[k]) < 1e-9:
                continue

            def cell(v: float, ref: float = float(lamb[k])) -> str:
                return f"{v:.5g} ({100 * (v / ref - 1):+.2f} %)"

            cells = [cell(m["added_mass"][k]) for m in body["meshes"]] + [cell(ext[k]), f"{lamb[k]:.5g}"]
            out.append(f"| {kind} {body['semi_axes_m']} m | {axis} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doc", default="docs/validation.md")
    args = ap.parse_args()
    rows = run_cases(fast=False)
    table = to_markdown(rows)
    print(table, end="")
    replace_block(Path(args.doc), "crosscheck", table.rstrip("\n"))
    replace_block(Path(args.doc), "capytaine-meshes", meshes_table())
    failed = sum(not r.passed for r in rows)
    print(f"{len(rows) - failed}/{len(rows)} cross-check rows passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
