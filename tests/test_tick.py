"""The compiled tick (kernels/tick.py), the World and the Tick against independent codes.

- kernels/exact.py reproduces what CPython and numpy compute: held to `math.dist`, numpy's `dot`,
  CPython's `x ** 2` and exact rational arithmetic, on random inputs;
- the measurement's node velocity is MuJoCo's own `mj_objectVelocity` (C), bit for bit, and the
  world's readout is MuJoCo's data read by name;
- the compiled tick gives, bit for bit, the run that the same shipped parts give when called as
  Python objects (their own `__call__`, the law's own bookkeeping, `Measurement` and `Reference`
  objects handed across);
- observers read only the Tick: a run whose MuJoCo data cannot be read while observers run writes
  the same log;
- NUMBA_DISABLE_JIT=1 runs every kernel, the log's encoder included, as Python, and a run imports no
  SciPy.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
from fractions import Fraction

import mujoco
import numpy as np
import pytest
from numba import njit

from uuvtransport.config.schema import load_scenario
from uuvtransport.control.interface import Command, Measurement, Reference
from uuvtransport.kernels.exact import dist3, dot3, fma, pow_rt
from uuvtransport.sim.observers import McapRecorder, ProgressBar
from uuvtransport.sim.simulation import Simulation

_fma = njit(lambda a, b, c: fma(a, b, c))  # the intrinsic, callable from Python


def test_exact_arithmetic_is_cpythons_and_numpys():
    """dot3 is numpy's a.dot(b) (OpenBLAS's FMA loop), dist3 is math.dist, pow_rt(x, 2) is CPython's
    x ** 2 (C's pow, not x·x), fma is a·b + c rounded once (exact rationals)."""
    rng = np.random.default_rng(11)
    two = np.array([2.0])
    for _ in range(20000):
        a, b = rng.standard_normal(3) * 10.0 ** rng.uniform(-3, 3), rng.standard_normal(3)
        assert dot3(a, b) == float(a.dot(b))
        q = a + rng.standard_normal(3) * (rng.random() < 0.9)
        assert dist3(a, q) == math.dist(a.tolist(), q.tolist())
        x = float(a[0])
        assert pow_rt(x, two[0]) == x**2
        c = float(b[1])
        want = float(Fraction(float(a[1])) * Fraction(float(b[0])) + Fraction(c))
        assert _fma(float(a[1]), float(b[0]), c) == want
    for p, q in (([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), ([np.inf, 0.0, 0.0], [0.0, 1.0, 2.0])):
        assert dist3(np.array(p), np.array(q)) == math.dist(p, q)
    assert math.isnan(dist3(np.array([np.nan, 0.0, 0.0]), np.zeros(3)))


def test_node_velocity_is_mujocos_and_the_readout_its_data():
    """The measurement's payload-node velocity against mj_objectVelocity, bit for bit, along a run;
    the world's readout (poses, roll, cable lengths and ends) against MuJoCo's arrays read by name."""
    from uuvtransport.model import names

    sim = Simulation(load_scenario("single_lift", overrides={"duration_s": 3.0}), trace=False)
    tick = sim.reset()
    m, d = sim.model, sim.data
    node = m.site(names.PAYLOAD_NODE_SITE).id
    vel = np.zeros(6)
    bodies = [m.body(names.vehicle_body(i)).id for i in range(4)] + [m.body(names.PAYLOAD_BODY).id]
    n = 0
    while not tick.done:
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, node, vel, 0)
        np.testing.assert_array_equal(tick.measurement.payload_vel, vel[3:])
        w = tick.world
        np.testing.assert_array_equal(w.body_pos, d.xpos[bodies])
        np.testing.assert_array_equal(w.body_quat, d.xquat[bodies])
        r = d.xmat[bodies[:4]].reshape(4, 3, 3)
        np.testing.assert_array_equal(w.roll, np.arctan2(r[:, 2, 1], r[:, 2, 2]))
        cables = [m.tendon(names.cable_tendon(i)).id for i in range(4)]
        np.testing.assert_array_equal(w.cable_length, d.ten_length[cables])
        tow = [m.site(names.vehicle_site(i, "tow")).id for i in range(4)]
        np.testing.assert_array_equal(w.tow, d.site_xpos[tow])
        np.testing.assert_array_equal(w.qpos, d.qpos)
        tick = sim.step()
        n += 1
    assert n == 60


class _AsPython:
    """A part behind a plain Python object: the simulation cannot tell it is shipped, so it calls it."""

    def __init__(self, part: object) -> None:
        self.part = part

    def reset(self, *a: object) -> None:
        if hasattr(self.part, "reset"):
            self.part.reset(*a)  # type: ignore[attr-defined]

    def __call__(self, *a: object) -> object:
        return self.part(*a)  # type: ignore[operator]


@pytest.mark.parametrize(
    "name,duration",
    [("single_lift", 12.0), ("regression/combined_single", 42.0), ("regression/cable_break_single", 18.0),
     ("dynamic_obstacles", 12.0)],
)  # fmt: skip
def test_the_compiled_tick_is_the_python_parts_run(name, duration):
    """The same scenario and seed stepped by the compiled tick and by the shipped parts called as Python
    objects: every tick's measurement, reference, command, tensions and world state, the trace and the
    summary are the same numbers (the parts' own bookkeeping, not the compiled one, runs in the second)."""
    from uuvtransport.paths import scenario_path
    from uuvtransport.sim.build import make_controller, make_planner

    sc = load_scenario(scenario_path(name) if "/" in name else name, overrides={"duration_s": duration})
    a = Simulation(sc, trace=True)
    b = Simulation(
        sc, controller=_AsPython(make_controller(sc)), planner=_AsPython(make_planner(sc)), trace=True
    )
    ta, tb = a.reset(), b.reset()
    assert a._compiled and not b._compiled
    while True:
        for field in ("t", "status", "log"):
            assert getattr(ta, field) == getattr(tb, field)
        for group in ("measurement", "reference", "command"):
            ga, gb = getattr(ta, group), getattr(tb, group)
            for f in ga.__dataclass_fields__:
                x, y = getattr(ga, f), getattr(gb, f)
                if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
                    np.testing.assert_array_equal(x, y, err_msg=f"{group}.{f} at t = {ta.t}")
                else:
                    assert x == y, (group, f, ta.t)
        for f in ("tension", "peak_tension", "log_peak_tension"):
            np.testing.assert_array_equal(getattr(ta, f), getattr(tb, f))
        for f in ta.world.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(ta.world, f), getattr(tb.world, f), err_msg=f)
        if ta.done:
            assert tb.done
            break
        ta, tb = a.step(), b.step()
    ra, rb = a.result(), b.result()
    sa = {
        k: v
        for k, v in ra.summary.to_dict().items()
        if k not in ("wall_time_s", "realtime_factor", "controller")
    }
    sb = {
        k: v
        for k, v in rb.summary.to_dict().items()
        if k not in ("wall_time_s", "realtime_factor", "controller")
    }
    sa.pop("controller_additions"), sb.pop("controller_additions")
    assert json.dumps(sa) == json.dumps(sb)
    for f in ra.trace.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(ra.trace, f), getattr(rb.trace, f), err_msg=f)


class _NoData(Simulation):
    """A simulation whose MuJoCo model and data cannot be read while its observers run."""

    forbid = False

    @property
    def data(self):  # type: ignore[override]
        if self.forbid:
            raise AssertionError("an observer read sim.data")
        return super().data

    @property
    def model(self):  # type: ignore[override]
        if self.forbid:
            raise AssertionError("an observer read sim.model")
        return super().model

    @property
    def scene(self):  # type: ignore[override]
        if self.forbid:
            raise AssertionError("an observer read sim.scene")
        return super().scene


class _Guard:
    def __init__(self, ob: object) -> None:
        self.ob = ob

    def _call(self, name: str, sim: _NoData, x: object) -> None:
        sim.forbid = True
        try:
            getattr(self.ob, name)(sim, x)
        finally:
            sim.forbid = False

    def on_reset(self, sim: _NoData, tick: object) -> None:
        self._call("on_reset", sim, tick)

    def on_tick(self, sim: _NoData, tick: object) -> None:
        self._call("on_tick", sim, tick)

    def on_close(self, sim: _NoData, result: object) -> None:
        self._call("on_close", sim, result)


def test_observers_read_only_the_tick(tmp_path):
    """The MCAP recorder and the progress bar, with MuJoCo's data out of their reach, write the log a
    plain run writes (the same messages, byte for byte)."""
    from mcap.reader import make_reader

    sc = load_scenario("single_lift", overrides={"duration_s": 6.0})
    guarded = _NoData(sc, trace=False)
    guarded.observers += [
        _Guard(McapRecorder(tmp_path / "a", "x")),
        _Guard(ProgressBar(force=True, file=io.StringIO())),
    ]
    guarded.run(handle_signals=False)
    plain = Simulation(sc, trace=False, observers=[McapRecorder(tmp_path / "b", "x")])
    plain.run(handle_signals=False)

    def messages(p):
        with open(p / "run.mcap", "rb") as f:
            return [(c.topic, m.log_time, bytes(m.data)) for _, c, m in make_reader(f).iter_messages()]

    got, want = messages(tmp_path / "a"), messages(tmp_path / "b")
    assert len(got) == len(want) > 100 and got == want


_DEBUG = """
import json, sys
from uuvtransport.config.schema import load_scenario
from uuvtransport.io.log import read_run
from uuvtransport.sim.loop import run
r = run(load_scenario("single_lift"), sys.argv[1], duration=1.0, progress=False)
rec = read_run(r.mcap_path)
print(json.dumps({"summary": r.summary, "tension": rec.tension.tolist(), "tau_bar": rec.tau_bar.tolist(),
                  "payload": rec.payload.tolist(), "n": len(rec.t)}))
"""


def test_disable_jit_runs_the_tick_and_the_log_as_python(tmp_path):
    """NUMBA_DISABLE_JIT=1 (to step through the kernels in a debugger): the compiled tick, the log's
    encoder and the MCAP writer run as plain Python, and the log holds the jitted run's numbers (to
    1e-9, as the summary test in test_kernels_control.py)."""
    outs = []
    for flag in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": flag}
        cmd = [sys.executable, "-c", _DEBUG, str(tmp_path / flag)]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        outs.append(json.loads(p.stdout.strip().splitlines()[-1]))
    jit, py = outs
    assert jit["n"] == py["n"] == 5  # ticks 0, 4, 8, 12, 16 of 1 s at 20 Hz, logged at 5 Hz
    for k in ("tension", "tau_bar", "payload"):
        np.testing.assert_allclose(py[k], jit[k], rtol=1e-9, atol=1e-12)
    assert py["summary"]["rms_edge_error_m"] == pytest.approx(jit["summary"]["rms_edge_error_m"], rel=1e-9)


def test_a_run_imports_no_scipy_and_numba_still_has_blas():
    """A run loads no SciPy (kernels.start_numba keeps numba's BLAS probe from importing it), and a
    numba function with a matrix product compiled afterwards in the same process still works."""
    code = (
        "import sys; from uuvtransport.config.schema import load_scenario; "
        "from uuvtransport.sim.loop import run; "
        "run(load_scenario('single_lift'), None, duration=0.2, progress=False); "
        "assert 'scipy.linalg' not in sys.modules, 'scipy.linalg imported'; "
        "import numpy as np; from numba import njit; "
        "f = njit(lambda a, b: a @ b); print(f(np.eye(3), np.ones(3)).tolist())"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip().splitlines()[-1] == "[1.0, 1.0, 1.0]"


def test_a_tick_made_from_a_row_is_a_dataclass_like_any_other():
    """A Tick's fields are read from its row on first use; dataclasses.replace, == and pickling see
    them all."""
    import dataclasses
    import pickle

    sim = Simulation(load_scenario("single_lift", overrides={"duration_s": 1.0}), trace=False)
    tick = sim.reset()
    assert isinstance(tick.measurement, Measurement) and isinstance(tick.reference, Reference)
    assert isinstance(tick.command, Command) and tick.command.w_hat_norm.shape == (4,)
    other = dataclasses.replace(tick, status="x")
    assert other.status == "x" and other.measurement is tick.measurement
    again = pickle.loads(pickle.dumps(tick))
    np.testing.assert_array_equal(again.command.tau_bar, tick.command.tau_bar)
    assert again.world is not None and np.array_equal(again.world.qpos, tick.world.qpos)
