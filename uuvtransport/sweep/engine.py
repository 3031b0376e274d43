"""The one pool: many runs on a local process pool or a Ray cluster, results as they finish.

`imap_unordered(fn, items, workers=, ray=)` calls a picklable, module-level `fn` on each item and
yields `(index, result)` as each finishes. Each worker process imports the package and warms the
kernels once (a 0.1 s simulation), then runs many items, so a run pays no start-up of its own.

- local (default): `concurrent.futures.ProcessPoolExecutor` over `workers` processes (default:
  every core), started with `spawn` (no forked MuJoCo or thread state); `workers=1` runs the items
  in this process, in order.
- Ray: `ray="local"` starts a local cluster of `workers` CPUs, `ray="ADDRESS"` joins one
  (`ray.init(address=...)`; the package must be importable on its nodes). Items go in batches
  (a few per CPU, not one task per run) and stream back with `ray.wait`; items are small
  (overrides, names), never scenarios' arrays.

`run_items` is the layer the sweep, `scripts/compare_controllers.py` and others use to run
scenarios: (scenario-or-overrides, tag) items, each a `RunRecord`.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from uuvtransport.config.schema import Scenario

__all__ = [
    "LOCAL_RAY",
    "RunRecord",
    "WorkerDied",
    "default_workers",
    "imap_unordered",
    "run_items",
    "run_item",
    "warm",
]

T = TypeVar("T")
R = TypeVar("R")

LOCAL_RAY = "local"  # ray="local": start a local Ray cluster
_BATCHES_PER_CPU = 4  # Ray: batches per CPU (a few, so that a slow batch does not hold the tail)
_WARMED = False


class WorkerDied(RuntimeError):
    """A worker process ended while running an item (killed, out of memory, a crash in C)."""


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def warm() -> None:
    """Import the simulator and compile (or load from numba's cache) every kernel: once per process."""
    global _WARMED
    if _WARMED:
        return
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.simulation import Simulation

    Simulation(load_scenario("single_lift", overrides={"duration_s": 0.1})).run(handle_signals=False)
    _WARMED = True


def _init_worker(warm_kernels: bool = True) -> None:
    # Ctrl-C is the parent's: it stops handing out items; a worker finishes the item it holds
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if warm_kernels:
        warm()


def _call(fn: Callable[[T], R], i: int, item: T) -> tuple[int, R]:
    return i, fn(item)


def _ray_batch(fn: Callable[[T], R], batch: list[tuple[int, T]]) -> list[tuple[int, R]]:
    """A Ray task: warm this worker (once), then run a batch of items."""
    warm()
    return [(i, fn(item)) for i, item in batch]


def imap_unordered(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    workers: int | None = None,
    ray: str | bool | None = None,
    batch_size: int | None = None,
    on_error: Callable[[int, BaseException], R] | None = None,
    warm: bool = True,
) -> Iterator[tuple[int, R]]:
    """Call `fn` on every item in worker processes; yield `(index, result)` as each finishes.

    Args:
        fn: a module-level function (picklable by reference) of one item.
        items: small, picklable arguments (names, overrides, paths).
        workers: processes (local) or CPUs of a started Ray cluster; default every core. 1 runs the
            items in this process, in order (no pool).
        ray: None for the local pool; "local" (or True) starts a local Ray cluster; any other
            string is the address of one to join.
        batch_size: Ray only: items per task (default: about 4 tasks per CPU).
        on_error: called with (index, exception) when `fn` raises or its worker dies; its value is
            yielded for that item. None: the exception propagates (the remaining items are cancelled).
        warm: warm each worker's kernels before its first item (local pool; Ray workers always warm).
    """
    todo = list(items)
    if not todo:
        return
    if ray is not None and ray is not False:
        yield from _imap_ray(fn, todo, workers, LOCAL_RAY if ray is True else str(ray), batch_size, on_error)
        return
    n = min(workers or default_workers(), len(todo))
    if n <= 1:
        for i, item in enumerate(todo):
            try:
                r = fn(item)
            except Exception as exc:
                if on_error is None:
                    raise
                r = on_error(i, exc)
            yield i, r
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker, initargs=(warm,))
    futs: dict[Future[tuple[int, R]], int] = {}
    try:
        futs = {pool.submit(_call, fn, i, item): i for i, item in enumerate(todo)}
        pending = set(futs)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                i = futs[f]
                try:
                    yield f.result()
                except BrokenProcessPool as exc:
                    if on_error is None:
                        raise
                    yield i, on_error(i, WorkerDied(f"the worker process died ({exc})"))
                except Exception as exc:
                    if on_error is None:
                        raise
                    yield i, on_error(i, exc)
    finally:
        # on an early exit (Ctrl-C, a consumer that stops) the items not started are dropped
        pool.shutdown(wait=True, cancel_futures=True)


def _imap_ray(
    fn: Callable[[T], R],
    todo: list[T],
    workers: int | None,
    address: str,
    batch_size: int | None,
    on_error: Callable[[int, BaseException], R] | None,
) -> Iterator[tuple[int, R]]:
    import ray as ray_mod

    started = False
    if not ray_mod.is_initialized():
        if address == LOCAL_RAY:
            ray_mod.init(
                num_cpus=workers or default_workers(),
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        else:
            ray_mod.init(address=address, log_to_driver=False)
        started = True
    try:
        cpus = int(ray_mod.cluster_resources().get("CPU", 1))
        size = batch_size or max(1, math.ceil(len(todo) / (_BATCHES_PER_CPU * max(1, cpus))))
        indexed = list(enumerate(todo))
        batches = [indexed[k : k + size] for k in range(0, len(indexed), size)]
        task: Any = ray_mod.remote(num_cpus=1, max_retries=0)(_ray_batch)
        refs = {task.remote(fn, b): b for b in batches}
        pending = list(refs)
        while pending:
            done, pending = ray_mod.wait(pending, num_returns=1)
            for ref in done:
                try:
                    out = ray_mod.get(ref)
                except Exception as exc:
                    if on_error is None:
                        raise
                    # a batch that failed as a whole (its worker died): each of its items failed
                    cause = exc if not isinstance(exc, ray_mod.exceptions.WorkerCrashedError) else None
                    out = [(i, on_error(i, cause or WorkerDied(str(exc)))) for i, _ in refs[ref]]
                yield from out
    finally:
        if started:
            ray_mod.shutdown()


# ---------------------------------------------------------------------------------- scenarios


@dataclass
class RunRecord:
    """What one run left: its status, summary.json's dict and its cost.

    Attributes:
        tag: the item's tag (a sweep's run id, a table's row name).
        status: the summary's status; "error" where the run raised; "failed" where its worker died.
        error: the exception's text ("" when none).
        wall_s: the whole run's wall time in its worker (scenario load, scene build, stepping), s.
        summary: summary.json's dict (None where the run never started).
        out_dir: where its log went (None without one).
    """

    tag: str
    status: str
    error: str
    wall_s: float
    summary: dict[str, Any] | None
    out_dir: str | None = None


Item = tuple[Scenario | Mapping[str, Any], str]


def run_item(job: tuple[Scenario | Mapping[str, Any], str, str | None, str | None]) -> RunRecord:
    """Run one scenario to its end in this process; never raises for a run that fails.

    Args:
        job: (the scenario, or overrides of `base`; the tag; the base scenario (name or path) for
            overrides; the folder for its run.mcap and summary.json, or None for none).
    """
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.simulation import Simulation

    what, tag, base, out_dir = job
    t0 = time.perf_counter()
    sim = None
    error = ""
    res = None
    try:
        if isinstance(what, Scenario):
            sc = what
        else:
            if base is None:
                raise ValueError("overrides need a base scenario")
            sc = load_scenario(base, overrides=what)
        sim = Simulation(sc)
        if out_dir is not None:
            from uuvtransport.sim.observers import McapRecorder

            sim.observers.append(McapRecorder(out_dir, command_line=f"uuvtransport sweep ({tag})"))
        res = sim.run(handle_signals=False)
    except Exception as exc:  # noqa: BLE001 - a run that raises is a row, never the end of the sweep
        error = f"{exc.__class__.__name__}: {exc}"
        if os.environ.get("UUVTRANSPORT_SWEEP_TRACEBACK"):
            error += "\n" + traceback.format_exc()
        if sim is not None and sim.tick is not None:
            try:
                res = sim.result()
            except Exception:  # noqa: BLE001 - no figures, the error says why
                res = None
    summary = res.summary.to_dict() if res is not None else None
    status = "error" if error else summary["status"] if summary else "error"
    return RunRecord(tag, status, error, time.perf_counter() - t0, summary, out_dir)


def _failed_record(tags: Sequence[str]) -> Callable[[int, BaseException], RunRecord]:
    def make(i: int, exc: BaseException) -> RunRecord:
        status = "failed" if isinstance(exc, WorkerDied) else "error"
        return RunRecord(tags[i], status, f"{exc.__class__.__name__}: {exc}", 0.0, None)

    return make


def run_items(
    items: Iterable[Item],
    *,
    base: str | Path | None = None,
    out_root: str | Path | None = None,
    workers: int | None = None,
    ray: str | bool | None = None,
) -> Iterator[RunRecord]:
    """Run scenarios on the chosen backend; yield each `RunRecord` as its run finishes.

    Args:
        items: (a `Scenario`, or dotted overrides of `base`; a tag naming the run). Pass overrides
            for Ray clusters: they travel small.
        base: the scenario (shipped name or path) that overrides apply to.
        out_root: write each run's run.mcap and summary.json into out_root/TAG; None writes nothing.
        workers, ray: as `imap_unordered`.
    """
    todo = list(items)
    tags = [tag for _, tag in todo]
    jobs = [
        (
            what,
            tag,
            None if base is None else str(base),
            None if out_root is None else str(Path(out_root) / tag),
        )
        for what, tag in todo
    ]
    for _, rec in imap_unordered(run_item, jobs, workers=workers, ray=ray, on_error=_failed_record(tags)):
        yield rec
