"""The figures the README's prose quotes are the ones the results table holds: each range is recomputed
from docs/results.md's generated `compare` block (scripts/compare_controllers.py) and must appear in the
README word for word, so a regenerated table with stale prose fails here."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _rows() -> list[dict[str, str]]:
    text = (REPO / "docs" / "results.md").read_text()
    block = re.search(r"<!-- compare:start -->\n(.*?)\n<!-- compare:end -->", text, flags=re.S)
    assert block
    lines = [ln for ln in block.group(1).splitlines() if ln.startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(head, (c.strip() for c in ln.strip("|").split("|")), strict=True)) for ln in lines[2:]]


def _num(cell: str) -> float:
    return float(cell.replace("%", "").strip())


def _span(values: list[float], fmt: str) -> str:
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _results_paragraph() -> str:
    readme = (REPO / "README.md").read_text()
    para = readme.split("## Results", 1)[1].split("\n## ", 1)[0]
    return " ".join(para.split())  # one line: the quoted figures may wrap


def test_readme_results_quote_the_table():
    rows = _rows()
    tuned = [r for r in rows if r["controller"] == "paper_tuned"]
    paper = [r for r in rows if r["controller"] == "paper"]
    lifts = [r for r in paper if r["status"] == "reached_goal"]
    base = [r for r in rows if r["controller"] == "baseline"]
    assert {r["status"] for r in tuned} == {"reached_goal"}
    expected = [
        f"forms the shape within {_span([_num(r['formed (s)']) for r in tuned], '{:.1f}')} s",
        f"settles within {max(_num(r['settling (s)']) for r in tuned):.1f} s",
        f"RMS edge error of {_span([_num(r['RMS e (m)']) for r in tuned], '{:.3f}')} m",
        f"tension peaks of {_span([_num(r['max tension (N)']) for r in tuned], '{:.0f}')} N",
        f"shape after {_span([_num(r['formed (s)']) for r in lifts], '{:.0f}')} s",
        f"out of tolerance {_span([_num(r['out of tol. after (%)']) for r in lifts], '{:.0f}')} %",
        f"RMS edge errors {_span([_num(r['RMS e (m)']) for r in lifts], '{:.3f}')} m",
        f"tension peaks {_span([_num(r['max tension (N)']) for r in paper], '{:.0f}')} N",
        f"stays at {_span([_num(r['RMS e (m)']) for r in base], '{:.2f}')} m",
    ]
    text = _results_paragraph()
    missing = [e for e in expected if e not in text]
    assert not missing, f"README's Results paragraph does not quote the table: {missing}"
