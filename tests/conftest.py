"""Shared fixtures: a loaded scenario, short runs made once per session, the command line in-process.

Spawning an interpreter costs ~1 s (numpy, MuJoCo, numba's cache); the command line is a function,
`uuvtransport.cli.main(argv) -> int`, so the tests call it in this process through `cli`. The few that
need a process of their own (signals, the console script's exit status, a fresh import) spawn one.
"""

from __future__ import annotations

import functools
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from uuvtransport.cli import main
from uuvtransport.config.schema import Scenario, load_scenario, scenario_to_toml
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.sim.loop import RunResult, run

# Every test file's kind (a marker, registered in pyproject.toml): `-m unit`, `-m kernels`, `-m contract`
# (the command line, the MCAP log, Rerun, dm_env and Gymnasium, files and signals), `-m regression`
# (closed-loop figures held to bounds or documents); `slow` marks the long runs within any kind. A new
# file gets its kind here: collection fails for a file with none.
KINDS: dict[str, str] = {
    **dict.fromkeys(
        ("test_adaptive_nn", "test_added_mass", "test_analysis", "test_cable", "test_cable_law",
         "test_config", "test_events", "test_formation", "test_guidance", "test_layering", "test_physics",
         "test_planner", "test_versions", "test_world_readouts", "test_docs_prose", "test_comms",
         "test_navigation", "test_sensors", "test_thrusters", "test_types"),
        "unit",
    ),
    **dict.fromkeys(("test_blas", "test_kernels_control", "test_log_fast", "test_tick"), "kernels"),
    **dict.fromkeys(
        ("test_api_inputs", "test_bad_input", "test_benchmarks", "test_cli", "test_crosscheck",
         "test_examples", "test_gym", "test_hostile", "test_live", "test_plot", "test_render",
         "test_replay", "test_run", "test_run_endings", "test_safe_writes", "test_same_bytes",
         "test_signals", "test_simulation", "test_sweep", "test_sweep_bounds", "test_validate",
         "test_sensing_outputs", "test_sensing_sim"),
        "contract",
    ),
    **dict.fromkeys(
        ("test_closed_loop", "test_docs_reproduce", "test_kinds", "test_regression", "test_soak"),
        "regression",
    ),
}  # fmt: skip


# A fresh clone's first closed-loop run compiles the kernels (~90 s of CPU, once: numba's disk cache
# keeps them). Done here once, before pytest-xdist starts its workers, rather than by every worker at
# once; a no-op when the cache is warm. A subprocess, so that this process stays as it was.
_WARM_UP = """
import tempfile
from uuvtransport import load_scenario, run
for name, extra in (("single_lift", {}), ("dynamic_obstacles", {}), ("single_lift", {"cable.segments": 4}),
                    ("realistic_single_lift", {})):  # the last: sensing, links and thrusters on
    sc = load_scenario(name, overrides={"duration_s": 0.3, **extra})
    with tempfile.TemporaryDirectory(prefix="uuvtransport-warm-") as out:
        run(sc, out, progress=False)
"""


def pytest_configure(config: pytest.Config) -> None:
    if hasattr(config, "workerinput") or config.option.collectonly:
        return  # a worker: the controller warmed the cache before starting it
    from uuvtransport.kernels import is_cached

    if not is_cached():
        subprocess.run([sys.executable, "-c", _WARM_UP], check=True, timeout=1800)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    missing = sorted({item.path.stem for item in items if item.path.stem not in KINDS})
    if missing:
        raise pytest.UsageError(f"tests/conftest.py KINDS has no kind for {', '.join(missing)}")
    for item in items:
        item.add_marker(getattr(pytest.mark, KINDS[item.path.stem]))


@pytest.fixture(scope="session")
def single_lift() -> Scenario:
    """The shipped single_lift scenario (frozen: safe to share)."""
    return load_scenario("single_lift")


@dataclass(frozen=True)
class ShortRun:
    """A run made by `short_run`: its scenario, seed, result and output folder (read only: shared)."""

    scenario: Scenario
    seed: int
    result: RunResult
    out: Path

    @property
    def mcap(self) -> Path:
        return self.out / "run.mcap"

    @functools.cached_property
    def record(self) -> RunRecord:
        """The log read back (once)."""
        return read_run(self.mcap)


@pytest.fixture(scope="session")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., ShortRun]:
    """`short_run(scenario="single_lift", *, duration=4.0, seed=None) -> ShortRun`.

    Each distinct (resolved scenario, duration s, seed) is run once per session, into its own temporary
    folder, and shared by every test that asks for it: tests must not write into `out`. `seed=None`
    means the scenario's own seed, resolved and recorded in `ShortRun.seed`.
    """
    cache: dict[tuple[str, float, int], ShortRun] = {}

    def get(
        scenario: str | Scenario = "single_lift", *, duration: float = 4.0, seed: int | None = None
    ) -> ShortRun:
        sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
        seed = sc.seed if seed is None else seed
        key = (scenario_to_toml(sc), float(duration), seed)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"{sc.name}_{duration:g}s_seed{seed}")
            result = run(sc, out, duration=duration, seed=seed, progress=False, command_line="pytest")
            cache[key] = ShortRun(sc, seed, result, out)
        return cache[key]

    return get


@dataclass(frozen=True)
class CliResult:
    """What one command line call gave: its exit status and what it printed."""

    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return self.err.strip("\n").splitlines()


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., CliResult]:
    """`cli(*argv, cwd=None) -> CliResult`: `uuvtransport ARGV` run in this process, from folder `cwd`.

    The exit status is main()'s return value, or the code of the SystemExit argparse raises for bad
    arguments (and --help). stdout and stderr are those of this call only.
    """

    def call(*argv: str | Path, cwd: str | Path | None = None) -> CliResult:
        if cwd is not None:
            monkeypatch.chdir(cwd)
        capsys.readouterr()  # what came before is not this call's
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        cap = capsys.readouterr()
        return CliResult(code, cap.out, cap.err)

    return call
