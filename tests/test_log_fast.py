"""The run log's bulk path against protobuf's own encoder and mcap's own reader.

`RunLog.write_frame` encodes a log tick's messages in compiled code (io/wire.py) and appends them to
the open chunk itself (io/mcapfile.py); `RunLog.tf`, `state`, ... `scene_cables` fill protobuf
messages and serialise them with upb, protobuf's C encoder. Independent: the expected bytes are
upb's, and the files are read back and their CRCs and indexes checked by the `mcap` package's reader.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader

from uuvtransport.io.log import RunLog, read_run

FRAMES = ["uuv_1", "uuv_2", "uuv_3", "uuv_4", "payload", "waypoint", "obstacle/ring"]
EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [0, 4], [1, 4], [2, 4], [3, 4]])
NAMES = ["ring", "box"]


def _values(rng: np.random.Generator, size: int) -> np.ndarray:
    """Random doubles with the values an encoder gets wrong: zeros, -0.0, NaN, ±inf, huge and tiny."""
    v = rng.normal(0.0, 10.0, size) * 10.0 ** rng.integers(-300, 300, size) * (rng.random(size) < 0.9)
    special = rng.random(size)
    v[special < 0.15] = 0.0
    v[(special > 0.15) & (special < 0.2)] = -0.0
    v[(special > 0.2) & (special < 0.22)] = np.nan
    v[(special > 0.22) & (special < 0.24)] = np.inf
    v[(special > 0.24) & (special < 0.25)] = -np.inf
    return v


def _one_by_one(log: RunLog, t: float, lay, vals: np.ndarray, has: tuple[bool, bool, bool]) -> None:
    """The same tick through the per-topic methods (upb)."""
    g = lambda name: lay.view(vals, name)  # noqa: E731
    log.tf(t, g("tf_pos"), g("tf_quat"))
    log.state(
        t, hand=g("hand"), body=g("body"), payload=g("payload"), payload_velocity=g("payload_velocity"),
        waypoint=g("waypoint"), waypoint_velocity=g("waypoint_velocity"), hand_velocity=g("hand_velocity"),
        pitch=g("pitch"), heading=g("heading"), roll=g("roll"), payload_swing_deg=float(g("swing")[0]),
        current=g("current"),
    )  # fmt: skip
    # the per-topic method computes the error itself: give it what the frame holds
    log.formation(t, edges=EDGES, desired=g("desired"), actual=g("actual"), scale=float(g("scale")[0]))
    log.cables(
        t, tension=g("tension"), length=g("length"), taut=g("taut") != 0, broken=g("broken") != 0,
        rest_length=g("rest_length"), peak_tension=g("peak_tension"),
    )  # fmt: skip
    log.control(
        t, tau_bar=g("tau_bar"), tau_hand=g("tau_hand"), phi_hat=g("phi_hat") if has[0] else None,
        w_hat_norm=g("w_hat_norm") if has[1] else None,
        disturbance_estimate=g("disturbance_estimate") if has[2] else None,
        disturbance_true=g("disturbance_true"),
    )  # fmt: skip
    log.obstacles(
        t, names=NAMES, center=g("obstacle_center"), size=g("obstacle_size"),
        exponents=g("obstacle_exponents"), velocity=g("obstacle_velocity"),
    )  # fmt: skip
    pts = g("cable_points")
    log.scene_cables(t, tow=pts[0::2], hook=pts[1::2], rgba=g("cable_colors")[0::2])


def _messages(data: bytes) -> list[tuple[str, int, bytes]]:
    with io.BytesIO(data) as f:
        r = make_reader(f, validate_crcs=True)
        return [(c.topic, m.log_time, bytes(m.data)) for _, c, m in r.iter_messages(log_time_order=False)]


@pytest.mark.parametrize("has", [(True, True, True), (False, False, False)])
def test_bulk_messages_are_upbs_bytes(has):
    """Every per-tick message written by `write_frame` is byte for byte what upb makes of the same
    values through the per-topic methods (zeros left out, -0.0 kept, NaN and inf as they are)."""
    rng = np.random.default_rng(5)
    out = {}
    for mode in ("upb", "bulk"):
        buf = io.BytesIO()
        log = RunLog(buf, {"package_version": "x"}, "", FRAMES)
        lay = log.frame_layout(len(EDGES), EDGES, NAMES, has)
        rng = np.random.default_rng(5)
        for k in range(40):
            t = 0.05 * k if k < 39 else 1.23456789e4
            vals = _values(rng, lay.size)
            lay.view(vals, "t")[0] = t
            lay.view(vals, "error")[:] = lay.view(vals, "actual") - lay.view(vals, "desired")
            for name in ("taut", "broken"):
                lay.view(vals, name)[:] = rng.random(4) < 0.5
            pts, cols = lay.view(vals, "cable_points"), lay.view(vals, "cable_colors")
            cols[1::2] = cols[0::2]  # the per-topic method colours both ends of a cable alike
            if mode == "upb":
                _one_by_one(log, t, lay, vals, has)
            else:
                log.write_frame(t, vals)
            del pts
        log.close({"status": "timeout"})
        out[mode] = _messages(buf.getvalue())
    assert len(out["bulk"]) == len(out["upb"]) == 40 * 7
    topics = ["/tf", "/uuvtransport/state", "/uuvtransport/formation", "/uuvtransport/cables",
              "/uuvtransport/control", "/uuvtransport/obstacles", "/uuvtransport/scene"]  # fmt: skip
    order = {t: i for i, t in enumerate(topics)}
    key = lambda m: (m[1], order[m[0]])  # noqa: E731
    for (ta, la, da), (tb, lb, db) in zip(
        sorted(out["upb"], key=key), sorted(out["bulk"], key=key), strict=True
    ):
        assert (ta, la) == (tb, lb)
        assert da == db, ta


def test_a_log_in_many_chunks_reads_back_whole(tmp_path):
    """Thousands of frames over several chunks: mcap's reader checks the CRCs, the summary's counts and
    the indexes; `read_run` decodes every tick in order."""
    path = tmp_path / "run.mcap"
    rng = np.random.default_rng(1)
    with open(path, "wb") as f:
        log = RunLog(f, {"package_version": "x"}, "", FRAMES)
        lay = log.frame_layout(len(EDGES), EDGES, NAMES, (True, True, True))
        log.event(0.0, "start")
        n = 2500
        for k in range(n):
            vals = rng.normal(size=lay.size)
            lay.view(vals, "t")[0] = 0.2 * k
            log.write_frame(0.2 * k, vals)
        log.event(0.2 * n, "end", "error")
        log.close({"status": "timeout"})
    with open(path, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        s = r.get_summary()
        got = sum(1 for _ in r.iter_messages())
    assert s.statistics.chunk_count >= 3 and len(s.chunk_indexes) == s.statistics.chunk_count
    assert got == s.statistics.message_count == 7 * n + 2
    assert sum(s.statistics.channel_message_counts.values()) == got
    rec = read_run(path)
    np.testing.assert_array_equal(rec.t, 0.2 * np.arange(n))
    assert [e[2] for e in rec.events] == ["start", "end"] and rec.summary == {"status": "timeout"}
