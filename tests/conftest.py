"""Shared fixtures: a loaded scenario, short runs made once per session, the command line in-process.

Spawning an interpreter costs ~1 s (numpy, MuJoCo, numba's cache); the command line is a function,
`uuvtransport.cli.main(argv) -> int`, so the tests call it in this process through `cli`. The few that
need a process of their own (signals, the console script's exit status, a fresh import) spawn one.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from uuvtransport.cli import main
from uuvtransport.config.schema import Scenario, load_scenario, scenario_to_toml
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.sim.loop import RunResult, run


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
