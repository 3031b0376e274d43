"""The soak run (issue 6, item 6): an hour simulated, no memory drift, no step-time growth, a readable log.

`python benchmarks/soak.py` prints the same figures.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "soak", Path(__file__).resolve().parent.parent / "benchmarks" / "soak.py"
)
assert _spec is not None and _spec.loader is not None
_soak = importlib.util.module_from_spec(_spec)
sys.modules["soak"] = _soak  # dataclasses look their module up there
_spec.loader.exec_module(_soak)
format_soak, soak, soak_scenario, step_time_check = (
    _soak.format_soak,
    _soak.soak,
    _soak.soak_scenario,
    _soak.step_time_check,
)


class MemoryDrift(AssertionError):
    """RSS grew by more than the allowed drift over the run."""


@pytest.mark.slow
def test_soak_an_hour_without_drift(tmp_path):
    r = soak(3600.0, chunk_s=300.0, out_dir=tmp_path)
    print(format_soak(r))
    assert len(r.chunks) == 12
    for name in ("step_time", "log", "status"):
        ok, words = r.checks[name]
        assert ok, f"{name}: {words}"
    assert r.log_ticks == round(3600.0 * soak_scenario().sim.log_rate_hz)
    ok, words = r.checks["memory"]
    if not ok:
        raise MemoryDrift(words)


def _chunks(walls: list[float], chunk_s: float = 300.0) -> list[dict[str, float]]:
    return [{"sim_t_s": chunk_s * (i + 1), "chunk_wall_s": w} for i, w in enumerate(walls)]


def test_step_time_check_ignores_a_hiccup_and_catches_growth():
    """A slow chunk now and then (the machine) passes; every late chunk slower (a leak) fails."""
    steady = [2.5] * 12
    assert step_time_check(_chunks(steady))[0]
    hiccup = steady[:10] + [6.0, 2.5]
    assert step_time_check(_chunks(hiccup))[0]
    growth = [2.5 * (1.0 + 0.05 * i) for i in range(12)]  # 1.5x slower by the end
    ok, words = step_time_check(_chunks(growth))
    assert not ok and "allowed × 1.3" in words
