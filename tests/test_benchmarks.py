"""Every benchmarks/ script still imports against the package (one crashed on import for a while)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.mark.parametrize("path", sorted(BENCH.glob("*.py")), ids=lambda p: p.name)
def test_benchmark_imports_and_has_a_main(path):
    spec = importlib.util.spec_from_file_location(f"bench_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there (benchmarks/soak.py)
    spec.loader.exec_module(mod)  # its names resolve: nothing it imports has gone
    assert callable(getattr(mod, "main", None)), f"{path.name} has no main()"
