"""Replace a generated block in a Markdown page: the text between its NAME:start and NAME:end comments.

Shared by the scripts that write tables into docs/ (compare_controllers.py, measure_paper_law.py).
"""

from __future__ import annotations

import re
from pathlib import Path


def replace_block(doc: Path, marker: str, md: str) -> None:
    """Write `md` between the page's `marker` start and end comments (exactly one such block).

    Raises:
        SystemExit: the page has no such block, or more than one.
    """
    block = f"<!-- {marker}:start -->\n{md}\n<!-- {marker}:end -->"
    new, n = re.subn(rf"<!-- {marker}:start -->.*?<!-- {marker}:end -->", block, doc.read_text(), flags=re.S)
    if n != 1:
        raise SystemExit(f"{doc}: expected one <!-- {marker}:start --> ... <!-- {marker}:end --> block")
    doc.write_text(new)
    print(f"updated {doc}")
