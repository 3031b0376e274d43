"""The compiled hot path (numba): one production implementation per equation.

Each kernel takes plain numpy arrays, grouped into typing.NamedTuples where there are many (numba
takes them as tuples, read by field name), and `uuvtransport.reference` writes the same equations
plainly; the tests hold each kernel to that oracle. Kernels compile on first use and are cached on
disk (`cache=True`); `warm_up()` loads or compiles them all, once, before a run's first tick.

Debugging: with the environment variable NUMBA_DISABLE_JIT=1 every kernel runs as the plain Python
it is written in (about 3x slower, the same numbers; tests/test_kernels_control.py checks a closed
loop both ways), so a debugger (pdb, an IDE's breakpoints) steps through it line by line, e.g.
``NUMBA_DISABLE_JIT=1 python -m pdb -m uuvtransport.cli run single_lift --duration 2``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["warm_up", "is_cached", "bind"]

_WARM = False
_MODULES = ("law", "measure", "metrics", "flow", "scale", "nav")  # geometry.py compiles into its callers


def bind(kernel: Any, *args: object) -> Any:
    """The compiled entry point of `kernel` for the types of `args` (compiled or loaded now).

    Calling it skips numba's per-call typing of the arguments (~1 µs per NamedTuple argument), so the
    caller must pass arguments of exactly these types (C-contiguous arrays of the same dtypes and
    ranks): each caller builds its arguments the one way. Under NUMBA_DISABLE_JIT=1 it is the
    plain function.
    """
    if not hasattr(kernel, "compile"):
        return kernel
    from numba import typeof

    return kernel.compile(tuple(typeof(a) for a in args))


def is_cached() -> bool:
    """Whether numba's disk cache holds this package's kernels (else the first run compiles them).

    Looks for numba's index files (`<module>.<function>-<line>.py<version>.nbi`) in the kernels'
    `__pycache__` or NUMBA_CACHE_DIR; a best guess that never compiles anything.
    """
    import os
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    roots = [here / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    found = {p.name.split(".")[0] for r in roots if r.is_dir() for p in r.rglob(f"*.{tag}.nbi")}
    return all(m in found for m in _MODULES)


def warm_up(notify: Callable[[str], None] | None = None) -> None:
    """Load (or compile, the first time on a machine) every kernel now, on small dummy inputs of the
    types the sim loop passes, so that a run's first tick does not pay for it (~1 s from the disk
    cache, a minute or so to compile). Idempotent.

    Args:
        notify: called with one line before compiling when the disk cache is empty (the command
            line prints it, so that a first run that is silent for a while is not taken for hung).
    """
    global _WARM
    if _WARM:
        return
    if notify is not None and not is_cached():
        notify("compiling kernels (first run only, ~10-25 s)")
    from uuvtransport.kernels import flow, nav, scale
    from uuvtransport.kernels.law import LawBuffers, LawGains, LawInput, LawMemory, tick_kernel
    from uuvtransport.kernels.measure import Kinematics, vehicle_kinematics
    from uuvtransport.kernels.metrics import (
        FrameArrays,
        FrameBuffers,
        FrameIds,
        FrameInput,
        log_frame,
        sphere_gaps,
        tick_figures,
    )

    # the law, on a square of four vehicles over the payload node (n = 5, k = 4, m = 9)
    p = np.array([[1.0, -1.0, 2.0], [1.0, 1.0, 2.0], [-1.0, 1.0, 2.0], [-1.0, -1.0, 2.0], [0.0, 0.0, 0.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]], dtype=np.int64)
    d = np.sqrt(((p[edges[:, 0]] - p[edges[:, 1]]) ** 2).sum(axis=1))
    n, k, m, hidden = 5, 4, 9, 9
    z3, zk3 = np.zeros(3), np.zeros((k, 3))
    gains = LawGains(
        L=0.5, cos_floor=0.5, k_a=1.0, k_v=1.0, k_m=0.5, k_o=1.0, k_c=1.0, lam=np.ones(12), s=1.0,
        phi_leak=0.0, phi_deadzone=0.0, pitch_guard=1.0, pitch_kp=1.0, pitch_kd=1.0, inv_lp=0.5,
        inv_lv=1.0, rcond=1e-8,
        use_nn=True, adapt=True, freeze_when_saturated=True, limits=np.ones(3),
        act=np.arange(k, dtype=np.int64), leader=4,
    )  # fmt: skip
    inp = LawInput(
        p=p, v=np.zeros((n, 3)), theta=np.zeros(k), phi=np.zeros(k), eta=zk3.copy(),
        enabled=np.ones(k, dtype=np.bool_), edges=edges, d=d, d_dot=np.zeros(m), waypoint=z3, waypoint_vel=z3,
        shape=p - p[4], dt=0.05, vf_gain=0.9, vf_seed=True,
    )  # fmt: skip
    mem = LawMemory(np.zeros((k, 12)), np.zeros((k, hidden, 3)), np.zeros((k, 10, hidden)), np.zeros((n, 3)))
    e3, ek = np.empty((n, 3)), np.empty((k, 3))
    out = LawBuffers(
        e3, e3.copy(), e3.copy(), np.empty(m), np.empty(m), np.empty((m, 3 * n)), ek, ek.copy(), ek.copy(),
        ek.copy(), np.empty(k, dtype=np.bool_), np.empty(1, dtype=np.bool_),
    )  # fmt: skip
    tick_kernel(gains, inp, mem, out)

    one = np.zeros(1, dtype=np.int64)
    vehicle_kinematics(
        np.eye(3).reshape(1, 9), np.zeros(6), one, one, 0.5,
        Kinematics(np.empty((1, 3)), np.empty(1), np.empty(1), np.empty((1, 3))),
    )  # fmt: skip

    e2 = edges[[0, 5]]
    tick_figures(np.zeros((4, 3)), np.ones(3), e2, np.ones(2), np.ones(4), 0.1, np.ones((4, 3)), np.ones(3),
                 np.zeros(4, dtype=np.bool_))  # fmt: skip
    sphere_gaps(np.zeros((1, 3)), one, one, np.ones(1), np.empty((1, 1)))
    four, m4 = np.zeros(4, dtype=np.int64), np.zeros((4, 3))
    log_frame(
        FrameArrays(np.zeros((1, 3)), np.zeros((1, 4)), np.zeros((1, 9)), np.zeros((1, 3)), np.ones(1)),
        FrameIds(one, four, four, four, four),
        FrameInput(m4, np.ones(3), e2, np.ones(4), m4, np.zeros(4, dtype=np.bool_), 0.1, 5.0),
        FrameBuffers(
            np.empty((1, 3)), np.empty((1, 4)), np.empty(4), np.empty(2), np.empty(4),
            np.empty(4, dtype=np.bool_),
            np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 4)),
        ),
    )  # fmt: skip

    # the planner's and the navigation filter's kernels (their dummy inputs live with them)
    flow.warm_up()
    scale.warm_up()
    nav.warm_up()
    _WARM = True
