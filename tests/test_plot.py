"""Plot: a run's log becomes the paper-style PNG figures; figures without data are skipped, not faked."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from uuvtransport.io.log import read_run
from uuvtransport.viz.plot import FIGURES, available_figures, plot

DURATION_S = 4.0
PKG = Path(__file__).resolve().parent.parent / "uuvtransport"


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.loop import run

    # the baseline PD law logs no ϕ̂, Ŵ or estimate, whatever the shipped scenario's default law is
    sc = load_scenario("single_lift")
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind="baseline"))
    base = tmp_path_factory.mktemp("plot_runs")
    run(sc, base / "baseline", duration=DURATION_S, progress=False)
    # the paper's law logs ϕ̂, ‖Ŵ‖ and its disturbance estimate
    paper = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind="paper"))
    run(paper, base / "adaptive", duration=DURATION_S, progress=False)
    return {"baseline": base / "baseline" / "run.mcap", "adaptive": base / "adaptive" / "run.mcap"}


def test_all_figures_written_when_the_log_has_their_data(runs, tmp_path):
    out = tmp_path / "figs"
    paths = plot(runs["adaptive"], out, verbose=False)
    assert [p.stem for p in paths] == list(FIGURES)
    for p in paths:
        assert p.parent == out and p.suffix == ".png"
        assert p.stat().st_size > 20_000, p  # a real figure, not an empty canvas
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_without_data_are_skipped_and_reported(runs, tmp_path, capsys):
    record = read_run(runs["baseline"])
    why = available_figures(record)
    absent = {k for k, v in why.items() if v is not None}
    # the baseline PD law has no NN weights, parameters or disturbance estimate
    assert absent == {"nn_weights", "phi_hat", "disturbance"}
    paths = plot(runs["baseline"], tmp_path, verbose=True)
    assert {p.stem for p in paths} == set(FIGURES) - absent
    assert not any((tmp_path / f"{k}.png").exists() for k in absent)
    err = capsys.readouterr().err
    for k in absent:
        assert f"skipped {k}.png" in err


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(("." * node.level) + node.module)
    return out


@pytest.mark.parametrize("name", ["replay.py", "render.py", "plot.py", "plan_figure.py"])
def test_readers_never_import_the_sim_loop_or_mcap(name):
    imports = _imports(PKG / "viz" / name)
    assert not {i for i in imports if i == "uuvtransport.sim" or i.startswith("uuvtransport.sim.")}
    assert not {i for i in imports if i.split(".")[0] in ("mcap", "mcap_protobuf")}
