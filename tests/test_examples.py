"""Every example runs (short) and shows what it says."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_example_is_tested():
    assert {p.stem for p in EXAMPLES.glob("*.py")} == {"custom_controller", "seed_sweep"}


def test_custom_controller_example(capsys):
    out = _load("custom_controller").main(["--duration", "3"])
    assert out["SlotPD"]["controller"] == "SlotPD" and out["paper_tuned"]["controller"] == "paper_tuned"
    assert out["SlotPD"]["status"] == "timeout" and out["SlotPD"]["sim_time_s"] == pytest.approx(3.0)
    assert "SlotPD: timeout" in capsys.readouterr().out


def test_seed_sweep_example(capsys):
    rows = _load("seed_sweep").main(["--seeds", "1", "2", "--duration", "2"])
    assert [r["seed"] for r in rows] == [1, 2]
    assert rows[0]["rms_edge_error_m"] != rows[1]["rms_edge_error_m"]  # the seeds differ
    assert "over 2 seeds" in capsys.readouterr().out
