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

import atexit
import contextlib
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

from uuvtransport import signals
from uuvtransport.config.schema import Scenario

__all__ = [
    "LOCAL_RAY",
    "check_ray",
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


class _Skipped:
    """What a worker returns for an item it did not start because a stop signal came first."""


_SKIPPED = _Skipped()


def _init_worker(warm_kernels: bool = True, parent_pid: int = 0) -> None:
    # the one signal policy (uuvtransport.signals): the worker dies with its parent (even one killed
    # with SIGKILL), and a stop signal ends the run it holds as `interrupted` and starts no other
    signals.die_with_parent(parent_pid or os.getppid())
    # A worker's last step, once the pool has shut it down and multiprocessing has flushed its queues
    # (`util._exit_function` runs before the exit's atexit handlers): skip the interpreter's teardown,
    # ~0.3 s of CPU freeing numba's compiled code per worker, a few per cent of a sweep (issue 23).
    atexit.register(os._exit, 0)
    if warm_kernels and signals.received() is None:  # stopped while starting: no item will run
        warm()


def _call(fn: Callable[[T], R], i: int, item: T) -> tuple[int, R | _Skipped]:
    with signals.worker_item() as go:
        return (i, fn(item)) if go else (i, _SKIPPED)


_IN_RAY = False  # a Ray worker: Ray owns its signals (it stops a task with them), runs leave them be


def _ray_batch(fn: Callable[[T], R], batch: list[tuple[int, T]]) -> list[tuple[int, R]]:
    """A Ray task: warm this worker (once), then run a batch of items."""
    global _IN_RAY
    _IN_RAY = True
    warm()
    return [(i, fn(item)) for i, item in batch]


def _tell_workers(pool: ProcessPoolExecutor) -> Callable[[int], None]:
    """A stop callback: pass the stop on to the pool's workers as SIGINT (each ends its run whole)."""

    def tell(signum: int) -> None:  # noqa: ARG001 - whatever stopped the parent, the workers get SIGINT
        procs = getattr(pool, "_processes", None) or {}  # pid -> Process (the executor's own table)
        for pid in list(procs):
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGINT)

    return tell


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
    # the one signal policy: a stop signal (SIGINT, SIGTERM, SIGHUP) is recorded, never raised here;
    # the item in flight ends as its function ends it (a run: `interrupted`, its log whole), what
    # finished is still yielded, nothing more starts; the caller reads `signals.received()`
    if n <= 1:
        with signals.deferred():
            for i, item in enumerate(todo):
                if signals.received() is not None:
                    return
                try:
                    r = fn(item)
                except Exception as exc:
                    if on_error is None:
                        raise
                    r = on_error(i, exc)
                yield i, r
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker, initargs=(warm, os.getpid()))
    futs: dict[Future[tuple[int, R | _Skipped]], int] = {}
    with contextlib.ExitStack() as stack:
        # last in, first out: the stop callback goes before the pool is shut down
        stack.callback(pool.shutdown, wait=True, cancel_futures=True)
        tell = _tell_workers(pool)
        stack.enter_context(signals.deferred(tell))
        with signals.blocked_while_spawning():  # submit() starts the workers
            futs = {pool.submit(_call, fn, i, item): i for i, item in enumerate(todo)}
        pending = set(futs)
        stopping = False

        def on_exit(exc_type: Any, *_: object) -> bool:
            if exc_type is GeneratorExit:  # the consumer stopped early (an error while it wrote a
                tell(signal.SIGINT)  # result): the runs in flight end now, not at their own end
            return False

        stack.push(on_exit)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            if not stopping and signals.received() is not None:
                stopping = True  # drop what has not started; the workers end what they hold
                for f in pending:
                    f.cancel()
            for f in done:
                i = futs[f]
                if f.cancelled():
                    continue
                try:
                    got = f.result()
                except BrokenProcessPool as exc:
                    if on_error is None:
                        raise
                    if not stopping:
                        yield i, on_error(i, WorkerDied(f"the worker process died ({exc})"))
                    continue
                except Exception as exc:
                    if on_error is None:
                        raise
                    yield i, on_error(i, exc)
                    continue
                if not isinstance(got[1], _Skipped):
                    yield got  # type: ignore[misc]
            pending = {f for f in pending if not f.cancelled()}


def _imap_ray(
    fn: Callable[[T], R],
    todo: list[T],
    workers: int | None,
    address: str,
    batch_size: int | None,
    on_error: Callable[[int, BaseException], R] | None,
) -> Iterator[tuple[int, R]]:
    import logging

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
            ray_mod.init(address=address, log_to_driver=False, logging_level=logging.ERROR)
        started = True
    stack = contextlib.ExitStack()
    stack.enter_context(signals.deferred())  # a stop: cancel what is left, keep what finished
    try:
        cpus = int(ray_mod.cluster_resources().get("CPU", 1))
        size = batch_size or max(1, math.ceil(len(todo) / (_BATCHES_PER_CPU * max(1, cpus))))
        indexed = list(enumerate(todo))
        batches = [indexed[k : k + size] for k in range(0, len(indexed), size)]
        task: Any = ray_mod.remote(num_cpus=1, max_retries=0)(_ray_batch)
        refs = {task.remote(fn, b): b for b in batches}
        pending = list(refs)
        while pending:
            if signals.received() is not None:
                for ref in pending:
                    with contextlib.suppress(Exception):
                        ray_mod.cancel(ref)
                return
            done, pending = ray_mod.wait(pending, num_returns=1, timeout=0.5)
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
        stack.close()
        if started:
            ray_mod.shutdown()


RAY_CONNECT_TIMEOUT_S = 5.0  # s: how long `check_ray` waits for a cluster's head to answer
RAY_INSTALL_HINT = "pip install 'uuvtransport[ray]' (or pip install 'ray>=2.9')"


def check_ray(ray: str | bool | None, flag: str = "--ray") -> None:
    """Before anything runs or is written: Ray is installed, and a cluster's address answers.

    `ray` as `imap_unordered` takes it: None/False (no Ray), "local"/True (a local cluster), or an
    address: "HOST:PORT" or "ray://HOST:PORT" (a TCP connection to it must open within
    `RAY_CONNECT_TIMEOUT_S`), or "auto" (a cluster started on this machine with `ray start`).

    Raises:
        ScenarioError: naming `flag`, with the install hint or what did not answer (exit 2).
    """
    import importlib.util
    import socket

    from uuvtransport.config.schema import ScenarioError

    if ray is None or ray is False:
        return
    if importlib.util.find_spec("ray") is None:
        raise ScenarioError(flag, "", f"Ray is not installed; install it with {RAY_INSTALL_HINT}")
    if ray is True or ray == LOCAL_RAY:
        return
    address = str(ray)
    if address == "auto":
        found = os.environ.get("RAY_ADDRESS") or _ray_current_cluster()
        if not found:
            raise ScenarioError(
                flag, "", "expected a running Ray cluster for 'auto' (none found: start one with "
                "`ray start --head`), an address HOST:PORT, or --ray alone for a local one"
            )  # fmt: skip
        address = found
    hostport = address.removeprefix("ray://")
    host, sep, port_s = hostport.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port_s.isdigit() or not 0 < int(port_s) < 65536:
        raise ScenarioError(flag, "", f"expected a Ray address HOST:PORT (or ray://HOST:PORT), got {ray!r}")
    try:
        with socket.create_connection((host, int(port_s)), timeout=RAY_CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or exc.__class__.__name__)
        raise ScenarioError(
            flag,
            "",
            f"cannot reach a Ray cluster at {address} ({why} within {RAY_CONNECT_TIMEOUT_S:g} s); "
            "expected the address of a running cluster's head (`ray start --head` prints it), "
            "or --ray alone for a local cluster",
        ) from None


def _ray_current_cluster() -> str:
    """The address `ray start` left for this machine ("" when none)."""
    import tempfile

    p = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"
    try:
        return p.read_text().strip().splitlines()[0] if p.is_file() else ""
    except (OSError, IndexError):
        return ""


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


def run_item(job: tuple[Any, ...]) -> RunRecord:
    """Run one scenario to its end in this process; never raises for a run that fails.

    A stop signal (`uuvtransport.signals`) ends the run as `interrupted`, its log closed whole.

    Args:
        job: (the scenario, or overrides of `base`; the tag; the base scenario (name or path) for
            overrides; the folder for its run.mcap and summary.json, or None for none; optionally
            a folder above it from which down every folder must be real, `io.safe`).
    """
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.simulation import Simulation

    what, tag, base, out_dir = job[:4]
    root = job[4] if len(job) > 4 else None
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

            rec = McapRecorder(out_dir, command_line=f"uuvtransport sweep ({tag})", root=root)
            sim.observers.append(rec)
        res = sim.run(handle_signals=not _IN_RAY)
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
            None if out_root is None else str(out_root),  # out_root and TAG: real folders, never links
        )
        for what, tag in todo
    ]
    for _, rec in imap_unordered(run_item, jobs, workers=workers, ray=ray, on_error=_failed_record(tags)):
        yield rec
