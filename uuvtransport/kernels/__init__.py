"""The compiled hot path (numba): one production implementation per equation.

Each kernel takes plain numpy arrays, grouped into typing.NamedTuples where there are many (numba
takes them as tuples, read by field name), and `uuvtransport.reference` writes the same equations
plainly; the tests hold each kernel to that oracle. Kernels compile on first use and are cached on
disk (`cache=True`); the parts bind them to their arguments' types when they are built (`bind`), so a
run loads them before its first tick. `tick.control_tick` is a whole control tick in one call.

Debugging: with the environment variable NUMBA_DISABLE_JIT=1 every kernel runs as the plain Python
it is written in (about 3x slower, the same numbers; tests/test_kernels_control.py checks a closed
loop both ways), so a debugger (pdb, an IDE's breakpoints) steps through it line by line, e.g.
``NUMBA_DISABLE_JIT=1 python -m pdb -m uuvtransport.cli run single_lift --duration 2``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["warm_up", "is_cached", "bind", "Bound", "start_numba"]

_WARM = False
_MODULES = ("law", "measure", "metrics", "flow", "scale", "guide", "tick")  # the others compile into these


_NUMBA_STARTED = False


def start_numba() -> None:
    """Initialise numba's CPU target without letting its BLAS probe import SciPy.

    When numba first loads or compiles a function it imports `numba.np.arraymath`, which at import
    tries `import scipy.linalg.cython_blas` to learn whether BLAS is there (`_HAVE_BLAS`; ~0.3 s of
    CPU, scipy.linalg whole, on the reference machine). The kernels use no BLAS (`kernels.blas`), so
    that import is hidden for the probe alone: a `None` in `sys.modules` makes it fail at once, numba
    takes its documented no-BLAS branch (`_HAVE_BLAS = False`, which only makes np.correlate and
    np.convolve sum with a loop), and the entry is removed again, so a later `import scipy.linalg`, or a
    user's numba function with `np.dot` (numba imports SciPy when it compiles one), works as usual.
    Nothing of numba is changed. Skipped where SciPy's BLAS or numba's target is already loaded.
    """
    global _NUMBA_STARTED
    if _NUMBA_STARTED:
        return
    _NUMBA_STARTED = True
    import sys

    from numba import config

    name = "scipy.linalg.cython_blas"
    disabled = getattr(config, "DISABLE_JIT", False)
    if disabled or "numba.np.arraymath" in sys.modules or name in sys.modules:
        return
    sys.modules[name] = None  # type: ignore[assignment]  # import fails fast: "halted; None in sys.modules"
    try:
        import numba.np.arraymath  # noqa: F401  # its BLAS probe runs here
    finally:
        if name in sys.modules and sys.modules[name] is None:
            del sys.modules[name]


def bind(kernel: Any, *args: object) -> Any:
    """The compiled entry point of `kernel` for the types of `args` (compiled or loaded now).

    Calling it skips numba's per-call typing of the arguments (~1 µs per NamedTuple argument), so the
    caller must pass arguments of exactly these types (C-contiguous arrays of the same dtypes and
    ranks): each caller builds its arguments the one way. Under NUMBA_DISABLE_JIT=1 it is the
    plain function.
    """
    if not hasattr(kernel, "compile"):
        return kernel
    start_numba()
    from numba import typeof

    return kernel.compile(tuple(typeof(a) for a in args))


class Bound:
    """A kernel bound (`bind`) to the argument types of its first call: a part that may never call it
    (a planner's Python path, when the compiled tick runs it) pays nothing to load it at start-up."""

    __slots__ = ("kernel", "entry")

    def __init__(self, kernel: Any) -> None:
        self.kernel = kernel
        self.entry: Any = None

    def __call__(self, *args: Any) -> Any:
        entry = self.entry
        if entry is None:
            entry = self.entry = bind(self.kernel, *args)
        return entry(*args)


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
    """Get numba ready before a run's first tick: say so first (`notify`, one line) when the kernels are
    not in numba's disk cache, so that a first run that is silent while it compiles (a minute or so,
    once per installation) is not taken for hung. The kernels themselves are loaded (or compiled)
    where the parts bind them to their arguments' types (`bind`), all before a run's first tick.
    Idempotent.
    """
    global _WARM
    if _WARM:
        return
    start_numba()
    if notify is not None and not is_cached():
        notify("compiling kernels (first run only, ~30-60 s)")
    _WARM = True
