"""The soak run (issue 6, item 6): an hour simulated, no memory drift, no step-time growth, a readable log.

`python -m uuvtransport.regression --soak` (or benchmarks/soak.py) prints the same figures.
"""

from __future__ import annotations

import pytest

from uuvtransport.regression import format_soak, soak, soak_scenario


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
