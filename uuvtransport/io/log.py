"""The run log: MCAP with self-describing protobuf channels (the only module that touches MCAP).

Each channel carries its schema as a protobuf FileDescriptorSet, so the
`mcap` package's standard protobuf decoder reads every message with no
project code. `/tf` is `foxglove.FrameTransforms` and `/uuvtransport/events`
is `foxglove.Log`, which Foxglove and Rerun understand; the project's own
messages are defined here, in code, as a FileDescriptorProto (no protoc
step). Log time is simulation time in nanoseconds.

Writer choice: the plain `mcap` writer with protobuf messages built by
upb (protobuf's C backend). Measured on the 2-core reference machine it
writes ~100k small messages per second, which keeps logging at 10 Hz a few
per cent of the loop; see benchmarks/bench_loop.py. foxglove-sdk's writer
was measured against it (benchmarks/bench_log.py, docs/performance.md):
~3 µs a message less, within the spread between repeats, and it fails a
full disk message by message rather than with one error; it serves the
live view instead (`live=`, io/live.py), with the same message bytes.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.descriptor import FileDescriptor

from uuvtransport.fleet import N_VEHICLES
from uuvtransport.io.mcapfile import McapFile
from uuvtransport.io.wire import Program, append_frame, bound

__all__ = [
    "WALL_CLOCK_FIELDS",
    "TOPICS",
    "SENSING_TOPICS",
    "MESSAGES",
    "RunLog",
    "LOG_LEVEL",
    "RunRecord",
    "SensingRecord",
    "read_run",
]

_PACKAGE = "uuvtransport"
_F = descriptor_pb2.FieldDescriptorProto

# message name -> [(field name, type, label, message type name or "")]
_SCHEMA: dict[str, list[tuple[str, int, int, str]]] = {
    "Vector3": [
        ("x", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("y", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("z", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
    ],
    "Edge": [("i", _F.TYPE_UINT32, _F.LABEL_OPTIONAL, ""), ("j", _F.TYPE_UINT32, _F.LABEL_OPTIONAL, "")],
    "Values": [("values", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, "")],
    "State": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("hand", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("body", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("payload", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("payload_velocity", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("waypoint", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("waypoint_velocity", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("hand_velocity", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("pitch", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("heading", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("roll", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("payload_swing_deg", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("current", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
    ],
    "Formation": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("edges", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Edge"),
        ("desired", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("actual", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("error", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("scale", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
    ],
    "Cables": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("tension", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("length", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("taut", _F.TYPE_BOOL, _F.LABEL_REPEATED, ""),
        ("broken", _F.TYPE_BOOL, _F.LABEL_REPEATED, ""),
        ("rest_length", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        # the largest tension of each cable over every physics step since the previous message, N:
        # the snatch peaks that a sample at the log rate misses (the summary's maximum is their max)
        ("peak_tension", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
    ],
    "Control": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("tau_bar", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("tau_hand", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("phi_hat", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Values"),
        ("w_hat_norm", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),
        ("disturbance_estimate", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("disturbance_true", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
    ],
    "ObstacleState": [
        ("name", _F.TYPE_STRING, _F.LABEL_OPTIONAL, ""),
        ("center", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("size", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("exponents", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("velocity", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
    ],
    "Obstacles": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("obstacles", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "ObstacleState"),
    ],
}


def _add_messages(
    fdp: descriptor_pb2.FileDescriptorProto, schema: dict[str, list[tuple[str, int, int, str]]]
) -> None:
    """Add `schema`'s messages (name -> [(field, type, label, message type or "")], numbered in order)
    to the file descriptor."""
    for msg_name, fields in schema.items():
        m = fdp.message_type.add(name=msg_name)
        for num, (fname, ftype, label, tname) in enumerate(fields, start=1):
            f = m.field.add(name=fname, number=num, type=ftype, label=label)
            if tname:
                f.type_name = f".{_PACKAGE}.{tname}"


def _build_file() -> FileDescriptor:
    fdp = descriptor_pb2.FileDescriptorProto(name="uuvtransport.proto", package=_PACKAGE, syntax="proto3")
    _add_messages(fdp, _SCHEMA)
    pool = descriptor_pool.DescriptorPool()
    return pool.Add(fdp) and pool.FindFileByName("uuvtransport.proto")


_FILE = _build_file()
MESSAGES: dict[str, Any] = {
    name: message_factory.GetMessageClass(_FILE.message_types_by_name[name]) for name in _SCHEMA
}

# The sensing's messages (`uuvtransport.sensing`: navigation, acoustic links, thrusters), in a file of
# their own that imports uuvtransport.proto's Vector3 and Values: the contract's channels keep their
# schemas byte for byte, and runs with sensing off carry neither these channels nor their schemas.
_SENSING_SCHEMA: dict[str, list[tuple[str, int, int, str]]] = {
    # the fleet's estimate at a logged tick, beside the truth that /uuvtransport/state carries at the
    # same log time: what the planner and the controllers were given
    "Navigation": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("hand", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),  # estimated hand points, m
        ("body", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),  # estimated centres of mass, m
        ("payload", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),  # the payload node's track, m
        ("payload_velocity", _F.TYPE_MESSAGE, _F.LABEL_OPTIONAL, "Vector3"),
        ("hand_velocity", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),
        ("pitch", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # rad
        ("heading", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # rad
        ("roll", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # rad
        ("position_std", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # the filter's own, m
        ("heading_std", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # rad
        ("payload_std", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),  # m
        ("position_error", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # |estimate − truth| per vehicle, m
        ("heading_error", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # wrapped estimate − truth, rad
        ("payload_error", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),  # m
        ("cable_tension", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # the load cells' readings, N ([]: none)
        ("thrust", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),  # τ̄ the thrusters gave (tick mean)
        ("energy_wh", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # each vehicle's thrusters so far, W·h
    ],
    # what one vehicle knows of every node (4 vehicles, then the payload): as last received over the
    # acoustic links, extrapolated over its age where comms.extrapolate (its own row: its own estimate)
    "LinkView": [
        ("receiver", _F.TYPE_UINT32, _F.LABEL_OPTIONAL, ""),
        ("hand", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "Vector3"),  # m, 5 nodes
        ("age", _F.TYPE_DOUBLE, _F.LABEL_REPEATED, ""),  # s, 5 nodes
    ],
    "Links": [
        ("t", _F.TYPE_DOUBLE, _F.LABEL_OPTIONAL, ""),
        ("views", _F.TYPE_MESSAGE, _F.LABEL_REPEATED, "LinkView"),
        ("sent", _F.TYPE_UINT64, _F.LABEL_OPTIONAL, ""),  # packets so far
        ("delivered", _F.TYPE_UINT64, _F.LABEL_OPTIONAL, ""),  # packet-receiver pairs so far
        ("lost", _F.TYPE_UINT64, _F.LABEL_OPTIONAL, ""),
    ],
}


def _build_sensing_file() -> FileDescriptor:
    fdp = descriptor_pb2.FileDescriptorProto(
        name="uuvtransport_sensing.proto",
        package=_PACKAGE,
        syntax="proto3",
        dependency=["uuvtransport.proto"],
    )
    _add_messages(fdp, _SENSING_SCHEMA)
    pool = descriptor_pool.DescriptorPool()
    base = descriptor_pb2.FileDescriptorProto()
    _FILE.CopyToProto(base)
    pool.Add(base)
    pool.Add(fdp)
    return pool.FindFileByName("uuvtransport_sensing.proto")


_SENSING_FILE = _build_sensing_file()
SENSING_MESSAGES: dict[str, Any] = {
    name: message_factory.GetMessageClass(_SENSING_FILE.message_types_by_name[name])
    for name in _SENSING_SCHEMA
}

TOPICS: dict[str, Any] = {
    "/tf": FrameTransforms,
    "/uuvtransport/state": MESSAGES["State"],
    "/uuvtransport/formation": MESSAGES["Formation"],
    "/uuvtransport/cables": MESSAGES["Cables"],
    "/uuvtransport/control": MESSAGES["Control"],
    "/uuvtransport/obstacles": MESSAGES["Obstacles"],
    "/uuvtransport/events": Log,
    "/uuvtransport/scene": SceneUpdate,
}
# written only by runs with sensing, links or thrusters on (`RunLog(sensing=True)`)
SENSING_TOPICS: dict[str, Any] = {
    "/uuvtransport/navigation": SENSING_MESSAGES["Navigation"],
    "/uuvtransport/links": SENSING_MESSAGES["Links"],
}

# summary figures that depend on the machine, not the run: summary.json has them, the log's `summary`
# record does not, so the same scenario, seed and command line give a byte-identical run.mcap
WALL_CLOCK_FIELDS = ("wall_time_s", "realtime_factor")

LOG_LEVEL = {"info": Log.Level.INFO, "warning": Log.Level.WARNING, "error": Log.Level.ERROR}


def _descriptor_set(fd: FileDescriptor) -> bytes:
    """The FileDescriptorSet of `fd` and its dependencies, dependencies first."""
    out = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(f: FileDescriptor) -> None:
        if f.name in seen:
            return
        seen.add(f.name)
        for dep in f.dependencies:
            add(dep)
        f.CopyToProto(out.file.add())

    add(fd)
    return out.SerializeToString()


def _vecs(arr: np.ndarray) -> list[dict[str, float]]:
    """(k, 3) array -> repeated Vector3 initialisers."""
    return [{"x": x, "y": y, "z": z} for x, y, z in arr.tolist()]


def _vec(arr: np.ndarray) -> dict[str, float]:
    x, y, z = arr.tolist()
    return {"x": x, "y": y, "z": z}


def _set_vec(v: Any, arr: np.ndarray) -> None:
    v.x, v.y, v.z = arr.tolist()


def _set_vecs(field: Any, arr: np.ndarray) -> None:
    """Write (k, 3) arr into the k Vector3 messages of a template's repeated field, in place."""
    for v, (x, y, z) in zip(field, arr.tolist(), strict=True):
        v.x, v.y, v.z = x, y, z


def _add_vecs(field: Any, arr: np.ndarray) -> None:
    """Append (k, 3) arr to a repeated Vector3 field as k new messages."""
    for x, y, z in np.asarray(arr, dtype=float).reshape(-1, 3).tolist():
        field.add(x=x, y=y, z=z)


def _split_ns(t: float) -> tuple[int, int]:
    """t s -> (seconds, nanoseconds) of a google.protobuf.Timestamp."""
    return divmod(int(round(t * 1e9)), 1_000_000_000)


def _set_stamp(stamp: Any, t: float) -> None:
    stamp.seconds, stamp.nanos = _split_ns(t)


def _stamp(t: float) -> dict[str, int]:
    sec, nsec = _split_ns(t)
    return {"seconds": sec, "nanos": nsec}


# -- the per-tick topics in bulk (io.wire): one tick's values in one float64 vector -----------------


class FrameLayout:
    """Where a log tick's values lie in the vector `RunLog.write_frame` takes (`slots`: name -> (start,
    shape); `view(vals, name)`), for n vehicles, f /tf frames, m edges and k obstacles.

    The fields, SI units as the topics': t; tf_pos (f, 3), tf_quat (f, 4) (w, x, y, z); the state's
    hand, body, payload, payload_velocity, waypoint, waypoint_velocity, hand_velocity, pitch, heading,
    roll, swing, current; the formation's desired, actual, error (m,) and scale; the cables' tension,
    length, taut (1.0/0.0), broken, rest_length, peak_tension; the control's tau_bar, tau_hand,
    phi_hat (n, 12), w_hat_norm (n,), disturbance_estimate, disturbance_true (n, 3); the obstacles'
    center, size, exponents, velocity (k, 3); the scene's cable points (2n, 3) and colours (2n, 4).
    """

    def __init__(self, n: int, f: int, m: int, k: int) -> None:
        shapes: list[tuple[str, tuple[int, ...]]] = [
            ("t", (1,)), ("tf_pos", (f, 3)), ("tf_quat", (f, 4)),
            ("hand", (n, 3)), ("body", (n, 3)), ("payload", (3,)), ("payload_velocity", (3,)),
            ("waypoint", (3,)), ("waypoint_velocity", (3,)), ("hand_velocity", (n, 3)), ("pitch", (n,)),
            ("heading", (n,)), ("roll", (n,)), ("swing", (1,)), ("current", (3,)),
            ("desired", (m,)), ("actual", (m,)), ("error", (m,)), ("scale", (1,)),
            ("tension", (n,)), ("length", (n,)), ("taut", (n,)), ("broken", (n,)), ("rest_length", (n,)),
            ("peak_tension", (n,)),
            ("tau_bar", (n, 3)), ("tau_hand", (n, 3)), ("phi_hat", (n, 12)), ("w_hat_norm", (n,)),
            ("disturbance_estimate", (n, 3)), ("disturbance_true", (n, 3)),
            ("obstacle_center", (k, 3)), ("obstacle_size", (k, 3)), ("obstacle_exponents", (k, 3)),
            ("obstacle_velocity", (k, 3)),
            ("cable_points", (2 * n, 3)), ("cable_colors", (2 * n, 4)),
        ]  # fmt: skip
        self.slots: dict[str, tuple[int, tuple[int, ...]]] = {}
        self._spans: dict[str, tuple[int, int, tuple[int, ...]]] = {}
        at = 0
        for name, shape in shapes:
            size = int(np.prod(shape))
            self.slots[name] = (at, shape)
            self._spans[name] = (at, at + size, shape)
            at += size
        self.size = at
        self.offsets = np.array([a for a, _ in self.slots.values()], dtype=np.int64)
        self.n, self.f, self.m, self.k = n, f, m, k

    def at(self, name: str) -> int:
        return self.slots[name][0]

    def view(self, vals: np.ndarray, name: str) -> np.ndarray:
        a, b, shape = self._spans[name]
        return vals[a:b].reshape(shape)


def _num(desc: Any, name: str) -> int:
    return int(desc.fields_by_name[name].number)


def _sub(desc: Any, name: str) -> Any:
    return desc.fields_by_name[name].message_type


Emitter = Callable[[int], None]  # writes one field's instructions, given its field number


def _message(p: Program, desc: Any, fields: dict[str, Emitter]) -> None:
    """A message's fields (name -> emitter) in field-number order, as upb writes them."""
    for num, emit in sorted(((_num(desc, name), emit) for name, emit in fields.items()), key=lambda x: x[0]):
        emit(num)


def _nested(p: Program, num: int, body: Callable[[], None]) -> None:
    """A sub-message field: its fields are what `body` emits."""
    p.begin(num)
    body()
    p.end()


def _doubles(p: Program, desc: Any, fields: Sequence[tuple[str, int]]) -> None:
    """A message of double fields (name, slot)."""

    def one(slot: int) -> Emitter:
        return lambda num: p.double(num, slot)

    _message(p, desc, {name: one(slot) for name, slot in fields})


def _vec3(p: Program, desc: Any, slot: int) -> None:
    _doubles(p, desc, (("x", slot), ("y", slot + 1), ("z", slot + 2)))


def _vec3_field(p: Program, desc: Any, slot: int) -> Emitter:
    """A Vector3 sub-message field from vals[slot : slot + 3]."""
    return lambda num: _nested(p, num, lambda: _vec3(p, desc, slot))


def _repeated(p: Program, n: int, element: Callable[[int], Callable[[], None]]) -> Emitter:
    """A repeated message field of n elements, element r's fields emitted by element(r)."""

    def emit(num: int) -> None:
        for r in range(n):
            _nested(p, num, element(r))

    return emit


def _const(p: Program, data: bytes) -> Emitter:
    """A field whose whole encoding is constant (upb's bytes)."""
    return lambda num: p.const(data)


def _const_field(cls: Any, **fields: Any) -> bytes:
    """The bytes upb writes for these fields alone (a field's tag, length and value, or nothing)."""
    return bytes(cls(**fields).SerializeToString())


def _stamp_fields(p: Program, desc: Any) -> None:
    """A google.protobuf.Timestamp from ivals[0] (seconds) and ivals[1] (nanoseconds)."""
    _message(p, desc, {"seconds": lambda num: p.varint(num, 0), "nanos": lambda num: p.varint(num, 1)})


class _FramePrograms:
    """The per-tick topics' programs for one layout, and what writing them needs (`RunLog.write_frame`)."""

    def __init__(
        self,
        log: RunLog,
        layout: FrameLayout,
        frames: Sequence[str],
        edges: np.ndarray,
        names: Sequence[str],
        has: tuple[bool, bool, bool],
    ) -> None:
        L = layout
        at = L.at
        has_phi, has_w, has_est = has
        progs: list[tuple[str, Program]] = []

        # /tf: foxglove.FrameTransforms
        p = Program()
        d_tr = _sub(FrameTransforms.DESCRIPTOR, "transforms")
        d_ts, d_v3, d_q = _sub(d_tr, "timestamp"), _sub(d_tr, "translation"), _sub(d_tr, "rotation")
        tr_cls = message_factory.GetMessageClass(d_tr)

        def transform(i: int) -> Callable[[], None]:
            q = at("tf_quat") + 4 * i
            return lambda: _message(p, d_tr, {
                "timestamp": lambda num: _nested(p, num, lambda: _stamp_fields(p, d_ts)),
                "parent_frame_id": _const(p, _const_field(tr_cls, parent_frame_id="world")),
                "child_frame_id": _const(p, _const_field(tr_cls, child_frame_id=frames[i])),
                "translation": _vec3_field(p, d_v3, at("tf_pos") + 3 * i),
                "rotation": lambda num: _nested(p, num, lambda: _doubles(
                    p, d_q, (("w", q), ("x", q + 1), ("y", q + 2), ("z", q + 3)))),
            })  # fmt: skip

        _repeated(p, len(frames), transform)(_num(FrameTransforms.DESCRIPTOR, "transforms"))
        progs.append(("/tf", p))

        # /uuvtransport/state
        p, d = Program(), MESSAGES["State"].DESCRIPTOR
        dv = _sub(d, "payload")

        def vectors(key: str) -> Emitter:
            return _repeated(p, L.n, lambda r: lambda: _vec3(p, dv, at(key) + 3 * r))

        def packed(key: str, n: int) -> Emitter:
            return lambda num: p.packed(num, at(key), n)

        _message(p, d, {
            "t": lambda num: p.double(num, at("t")),
            "hand": vectors("hand"), "body": vectors("body"), "hand_velocity": vectors("hand_velocity"),
            **{k: _vec3_field(p, dv, at(k))
               for k in ("payload", "payload_velocity", "waypoint", "waypoint_velocity", "current")},
            "pitch": packed("pitch", L.n), "heading": packed("heading", L.n), "roll": packed("roll", L.n),
            "payload_swing_deg": lambda num: p.double(num, at("swing")),
        })  # fmt: skip
        progs.append(("/uuvtransport/state", p))

        # /uuvtransport/formation (the edge set is constant: upb's bytes of it)
        p, d = Program(), MESSAGES["Formation"].DESCRIPTOR
        pairs = [{"i": int(i), "j": int(j)} for i, j in np.asarray(edges).tolist()]
        _message(p, d, {
            "t": lambda num: p.double(num, at("t")),
            "edges": _const(p, _const_field(MESSAGES["Formation"], edges=pairs)),
            "desired": packed("desired", L.m), "actual": packed("actual", L.m), "error": packed("error", L.m),
            "scale": lambda num: p.double(num, at("scale")),
        })  # fmt: skip
        progs.append(("/uuvtransport/formation", p))

        # /uuvtransport/cables
        p, d = Program(), MESSAGES["Cables"].DESCRIPTOR

        def bools(key: str) -> Emitter:
            return lambda num: p.packed_bool(num, at(key), L.n)

        _message(p, d, {
            "t": lambda num: p.double(num, at("t")),
            **{k: packed(k, L.n) for k in ("tension", "length", "rest_length", "peak_tension")},
            "taut": bools("taut"), "broken": bools("broken"),
        })  # fmt: skip
        progs.append(("/uuvtransport/cables", p))

        # /uuvtransport/control (a field the command does not carry is left out)
        p, d = Program(), MESSAGES["Control"].DESCRIPTOR
        dv, dval = _sub(d, "tau_bar"), _sub(d, "phi_hat")
        control: dict[str, Emitter] = {
            "t": lambda num: p.double(num, at("t")),
            "tau_bar": vectors("tau_bar"), "tau_hand": vectors("tau_hand"),
            "disturbance_true": vectors("disturbance_true"),
        }  # fmt: skip
        if has_est:
            control["disturbance_estimate"] = vectors("disturbance_estimate")
        if has_phi:
            values = _num(dval, "values")
            control["phi_hat"] = _repeated(
                p, L.n, lambda r: lambda: p.packed(values, at("phi_hat") + 12 * r, 12)
            )
        if has_w:
            control["w_hat_norm"] = packed("w_hat_norm", L.n)
        _message(p, d, control)
        progs.append(("/uuvtransport/control", p))

        # /uuvtransport/obstacles
        if names:
            p, d = Program(), MESSAGES["Obstacles"].DESCRIPTOR
            d_o = _sub(d, "obstacles")
            d_ov = _sub(d_o, "center")

            def obstacle(j: int) -> Callable[[], None]:
                return lambda: _message(p, d_o, {
                    "name": _const(p, _const_field(MESSAGES["ObstacleState"], name=names[j])),
                    "center": _vec3_field(p, d_ov, at("obstacle_center") + 3 * j),
                    "size": _vec3_field(p, d_ov, at("obstacle_size") + 3 * j),
                    "exponents": _vec3_field(p, d_ov, at("obstacle_exponents") + 3 * j),
                    "velocity": _vec3_field(p, d_ov, at("obstacle_velocity") + 3 * j),
                })  # fmt: skip

            _message(
                p,
                d,
                {"t": lambda num: p.double(num, at("t")), "obstacles": _repeated(p, len(names), obstacle)},
            )
            progs.append(("/uuvtransport/obstacles", p))

        # /uuvtransport/scene: the cables as one line list (foxglove.SceneUpdate)
        p, d = Program(), SceneUpdate.DESCRIPTOR
        d_en = _sub(d, "entities")
        d_ln = _sub(d_en, "lines")
        d_pt, d_col = _sub(d_ln, "points"), _sub(d_ln, "colors")
        en_cls, ln_cls = message_factory.GetMessageClass(d_en), message_factory.GetMessageClass(d_ln)
        # the line's type, pose and thickness (fields 1-3) are constant: upb's bytes of them
        fixed = _const_field(
            ln_cls, type=LinePrimitive.Type.LINE_LIST, pose={"orientation": {"w": 1.0}}, thickness=0.02
        )
        pts, cols = at("cable_points"), at("cable_colors")

        def colour(r: int) -> Callable[[], None]:
            return lambda: _doubles(p, d_col, tuple((c, cols + 4 * r + q) for q, c in enumerate("rgba")))

        def line() -> None:
            _message(p, d_ln, {
                "type": _const(p, fixed),
                "points": _repeated(p, 2 * L.n, lambda r: lambda: _vec3(p, d_pt, pts + 3 * r)),
                "colors": _repeated(p, 2 * L.n, colour),
            })  # fmt: skip

        def entity() -> None:
            _message(p, d_en, {
                "timestamp": lambda num: _nested(p, num, lambda: _stamp_fields(p, _sub(d_en, "timestamp"))),
                "frame_id": _const(p, _const_field(en_cls, frame_id="world")),
                "id": _const(p, _const_field(en_cls, id="cables")),
                "lines": lambda num: _nested(p, num, line),
            })  # fmt: skip

        _nested(p, _num(d, "entities"), entity)
        progs.append(("/uuvtransport/scene", p))

        self.topics = [t for t, _ in progs]
        self.channels = np.array([log._channels[t] for t, _ in progs], dtype=np.int64)
        codes = [q.code for _, q in progs]
        consts = [q.consts for _, q in progs]
        self.codes = np.ascontiguousarray(np.concatenate(codes), dtype=np.int64)
        self.code_at = np.cumsum([0] + [len(c) for c in codes]).astype(np.int64)
        self.consts = np.concatenate(consts)
        self.const_at = np.cumsum([0] + [len(c) for c in consts])[:-1].astype(np.int64)
        # an upper bound on a tick's bytes: each instruction's largest encoding, and a record per message
        per = {1: 9, 2: 11, 3: 11, 4: 11, 5: 0, 6: 11, 7: 0}
        extra = {2: 8, 3: 1, 5: 1}  # per element of b: packed doubles, packed bools, constant bytes
        self.max_bytes = int(
            sum(per[int(op)] + extra.get(int(op), 0) * int(b) for op, _, _, b in self.codes) + 31 * len(progs)
        )
        self.scratch = np.zeros(self.max_bytes + 64, dtype=np.uint8)
        self.ivals = np.zeros(2, dtype=np.int64)
        self.layout = layout
        self.append: Any = None  # append_frame bound to its argument types at the first frame


class RunLog:
    """Writes one run's MCAP. A context manager: closing writes the summary and index.

    The per-tick messages are templates: each is built once per layout (how many vehicles, edges,
    optional controller fields) with its sub-messages present, then filled in place and serialised
    every log tick (measured ~40 % cheaper than building it from keyword arguments). Every field of
    a template is written each tick, so a message holds its own call's values and nothing of an
    earlier tick's (tests/test_run.py decodes them back).

    Args:
        path: the .mcap file to create, or a binary stream to write it to (flushed, not closed, by
            `close`: the caller puts the file in place, e.g. an `io.safe.AtomicFile`).
        run_meta: the `run` metadata record (string values).
        scenario_toml: the resolved scenario, stored as the `scenario` metadata record.
        frames: child frame names of `/tf` (uuv_1..uuv_4, payload, waypoint).
        live: also send every message to this `io.live.LiveServer` (the same topics, schemas and
            bytes), for a live view while the run goes; None: the file only.
        sensing: also register `SENSING_TOPICS` (a run with sensing, links or thrusters on); False
            leaves the file as the contract's topics alone.
    """

    def __init__(
        self,
        path: str | Path | IO[bytes],
        run_meta: dict[str, Any],
        scenario_toml: str,
        frames: Sequence[str],
        live: Any = None,
        sensing: bool = False,
    ) -> None:
        if isinstance(path, str | Path):
            self.path: Path | None = Path(path)
            self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
            self._own_stream = True
        else:
            self.path, self._stream, self._own_stream = None, path, False
        self._file = McapFile(
            self._stream, profile="", library=f"uuvtransport {run_meta.get('package_version', '')}"
        )
        self._channels: dict[str, int] = {}
        self._live = live
        topics = {**TOPICS, **SENSING_TOPICS} if sensing else TOPICS
        for topic, cls in topics.items():
            schema = _descriptor_set(cls.DESCRIPTOR.file)
            sid = self._file.register_schema(name=cls.DESCRIPTOR.full_name, encoding="protobuf", data=schema)
            self._channels[topic] = self._file.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=sid
            )
            if live is not None:
                live.channel(topic, cls.DESCRIPTOR.full_name, schema)
        self._file.add_metadata("run", {k: str(v) for k, v in run_meta.items()})
        self._file.add_metadata("scenario", {"toml": scenario_toml})
        self._frames = list(frames)
        self._closed = False
        self._obstacle_cache: dict[str, tuple[tuple[Any, ...], bytes]] = {}
        self._templates: dict[tuple[Any, ...], Any] = {}  # (topic, layout...) -> the message to fill
        self._frame: _FramePrograms | None = None
        self._frame_programs: dict[tuple[Any, ...], _FramePrograms] = {}

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        per = self._file.counts()
        return {topic: per[cid] for topic, cid in self._channels.items()}

    def _template(self, key: tuple[Any, ...], make: Callable[[], Any]) -> Any:
        """The template for `key` (its topic and layout), made by `make()` the first time."""
        tm = self._templates.get(key)
        if tm is None:
            tm = self._templates[key] = make()
        return tm

    def _write(self, topic: str, t: float, msg: Any, keep: bool = False) -> None:
        self._write_bytes(topic, t, msg.SerializeToString(), keep)

    def _write_bytes(self, topic: str, t: float, data: bytes, keep: bool = False) -> None:
        ns = int(round(t * 1e9))
        self._file.add_message(self._channels[topic], ns, data)
        if self._live is not None:
            # keep: a message written once (the scene's shapes), sent again to each later subscriber
            self._live.publish(topic, ns, data, keep)

    def tf(self, t: float, pos: np.ndarray, quat: np.ndarray) -> None:
        """`/tf`: (k, 3) positions, m, and (k, 4) quaternions (w, x, y, z) of the frames, in order."""

        def make() -> tuple[Any, list[Any]]:
            msg = FrameTransforms(
                transforms=[{"parent_frame_id": "world", "child_frame_id": n} for n in self._frames]  # type: ignore[misc]
            )
            return msg, list(msg.transforms)

        msg, items = self._template(("/tf",), make)
        for tr, (px, py, pz), (qw, qx, qy, qz) in zip(items, pos.tolist(), quat.tolist(), strict=True):
            _set_stamp(tr.timestamp, t)
            a, b = tr.translation, tr.rotation
            a.x, a.y, a.z = px, py, pz
            b.w, b.x, b.y, b.z = qw, qx, qy, qz
        self._write("/tf", t, msg)

    def state(
        self,
        t: float,
        *,
        hand: np.ndarray,
        body: np.ndarray,
        payload: np.ndarray,
        payload_velocity: np.ndarray,
        waypoint: np.ndarray,
        waypoint_velocity: np.ndarray,
        hand_velocity: np.ndarray,
        pitch: np.ndarray,
        heading: np.ndarray,
        roll: np.ndarray,
        payload_swing_deg: float,
        current: np.ndarray,
    ) -> None:
        """`/uuvtransport/state`: positions m, velocities m/s, angles rad (swing in degrees)."""
        m = self._template(
            ("/uuvtransport/state", len(hand), len(body), len(hand_velocity)),
            lambda: MESSAGES["State"](
                hand=[{}] * len(hand), body=[{}] * len(body), hand_velocity=[{}] * len(hand_velocity),
                payload={}, payload_velocity={}, waypoint={}, waypoint_velocity={}, current={},
            ),
        )  # fmt: skip
        m.t = t
        _set_vecs(m.hand, hand)
        _set_vecs(m.body, body)
        _set_vec(m.payload, payload)
        _set_vec(m.payload_velocity, payload_velocity)
        _set_vec(m.waypoint, waypoint)
        _set_vec(m.waypoint_velocity, waypoint_velocity)
        _set_vecs(m.hand_velocity, hand_velocity)
        m.pitch[:] = pitch.tolist()
        m.heading[:] = heading.tolist()
        m.roll[:] = roll.tolist()
        m.payload_swing_deg = payload_swing_deg
        _set_vec(m.current, current)
        self._write("/uuvtransport/state", t, m)

    def formation(
        self, t: float, *, edges: np.ndarray, desired: np.ndarray, actual: np.ndarray, scale: float
    ) -> None:
        """`/uuvtransport/formation`: per edge desired and actual length and error, m; the shape's scale."""
        # the edge set is the layout: it changes only when a vehicle drops out
        pairs = tuple(map(tuple, edges.tolist()))
        m = self._template(
            ("/uuvtransport/formation", pairs),
            lambda: MESSAGES["Formation"](edges=[{"i": i, "j": j} for i, j in pairs]),
        )
        m.t = t
        m.desired[:] = desired.tolist()
        m.actual[:] = actual.tolist()
        m.error[:] = (actual - desired).tolist()
        m.scale = scale
        self._write("/uuvtransport/formation", t, m)

    def cables(
        self,
        t: float,
        *,
        tension: np.ndarray,
        length: np.ndarray,
        taut: np.ndarray,
        broken: np.ndarray,
        rest_length: np.ndarray,
        peak_tension: np.ndarray | None = None,
    ) -> None:
        """`/uuvtransport/cables`: tension N, length m, per cable; `peak_tension` (4,) N, the largest
        tension over every physics step since the previous message."""
        m = self._template(("/uuvtransport/cables",), MESSAGES["Cables"])
        m.t = t
        m.tension[:] = tension.tolist()
        m.length[:] = length.tolist()
        m.taut[:] = taut.tolist()
        m.broken[:] = broken.tolist()
        m.rest_length[:] = rest_length.tolist()
        m.peak_tension[:] = [] if peak_tension is None else peak_tension.tolist()
        self._write("/uuvtransport/cables", t, m)

    def control(
        self,
        t: float,
        *,
        tau_bar: np.ndarray,
        tau_hand: np.ndarray,
        phi_hat: np.ndarray | None,
        w_hat_norm: np.ndarray | None,
        disturbance_estimate: np.ndarray | None,
        disturbance_true: np.ndarray | None,
    ) -> None:
        """`/uuvtransport/control`: τ̄ (N, N·m, N·m) as x, y, z; hand forces N; ϕ̂ 12 per UUV.

        A field given as None (a controller without ϕ̂, Ŵ or a disturbance estimate) is left out.
        """
        vecs = {
            "tau_bar": tau_bar,
            "tau_hand": tau_hand,
            "disturbance_estimate": disturbance_estimate,
            "disturbance_true": disturbance_true,
        }
        # the layout: how many rows each repeated message field has (0: left out)
        rows = {k: 0 if a is None else len(a) for k, a in (*vecs.items(), ("phi_hat", phi_hat))}

        def make() -> tuple[Any, list[Any]]:
            msg = MESSAGES["Control"](**{k: [{}] * n for k, n in rows.items() if n})
            return msg, list(msg.phi_hat)

        msg, phi_rows = self._template(("/uuvtransport/control", *rows.values()), make)
        msg.t = t
        for k, a in vecs.items():
            if a is not None:
                _set_vecs(getattr(msg, k), a)
        if phi_hat is not None:
            for row, vals in zip(phi_rows, phi_hat.tolist(), strict=True):
                row.values[:] = vals
        msg.w_hat_norm[:] = [] if w_hat_norm is None else w_hat_norm.tolist()
        self._write("/uuvtransport/control", t, msg)

    def obstacles(
        self,
        t: float,
        *,
        names: Sequence[str],
        center: np.ndarray,
        size: np.ndarray,
        exponents: np.ndarray,
        velocity: np.ndarray,
    ) -> None:
        """`/uuvtransport/obstacles`: per obstacle centre m, sizes m, exponents, velocity m/s."""
        # Protobuf fields concatenate: the message is its `t` followed by one length-delimited
        # record per obstacle, so each obstacle's record is serialised once and reused while its
        # state is unchanged (static obstacles: always).
        chunks = [MESSAGES["Obstacles"](t=t).SerializeToString()]
        for n, c, s, e, v in zip(
            names, center.tolist(), size.tolist(), exponents.tolist(), velocity.tolist(), strict=True
        ):
            key = (n, *c, *s, *e, *v)
            chunk = self._obstacle_cache.get(n)
            if chunk is None or chunk[0] != key:
                one = MESSAGES["Obstacles"](
                    obstacles=[{
                        "name": n,
                        "center": {"x": c[0], "y": c[1], "z": c[2]},
                        "size": {"x": s[0], "y": s[1], "z": s[2]},
                        "exponents": {"x": e[0], "y": e[1], "z": e[2]},
                        "velocity": {"x": v[0], "y": v[1], "z": v[2]},
                    }]
                )  # fmt: skip
                chunk = (key, one.SerializeToString())
                self._obstacle_cache[n] = chunk
            chunks.append(chunk[1])
        self._write_bytes("/uuvtransport/obstacles", t, b"".join(chunks))

    def scene_setup(
        self,
        t: float,
        *,
        ellipsoids: Sequence[tuple[str, str, np.ndarray, tuple[float, float, float, float]]],
        meshes: Sequence[
            tuple[str, str, np.ndarray, np.ndarray, np.ndarray, tuple[float, float, float, float]]
        ],
    ) -> None:
        """`/uuvtransport/scene` (foxglove.SceneUpdate): the bodies' shapes, once, for Foxglove's 3-D panel.

        Args:
            t: s.
            ellipsoids: (frame_id, entity id, full sizes (3,) m, rgba) drawn at their frame's origin; the
                frames are those of `/tf`, so Foxglove moves them with the logged poses.
            meshes: (frame_id, entity id, position (3,) m in that frame, vertices (v, 3) m, faces (f, 3),
                rgba): obstacle surfaces.
        """
        stamp = _stamp(t)
        entities: list[Any] = []  # dicts: protobuf builds the SceneEntity messages (its stubs want messages)
        for frame, eid, size, rgba in ellipsoids:
            sx, sy, sz = (float(v) for v in size)
            entities.append({
                "timestamp": stamp, "frame_id": frame, "id": eid, "frame_locked": True,
                "spheres": [{"pose": {"orientation": {"w": 1.0}}, "size": {"x": sx, "y": sy, "z": sz},
                             "color": dict(zip("rgba", rgba, strict=True))}],
            })  # fmt: skip
        for frame, eid, pos, verts, faces, rgba in meshes:
            entities.append({
                "timestamp": stamp, "frame_id": frame, "id": eid, "frame_locked": True,
                "triangles": [{"pose": {"position": _vec(np.asarray(pos, dtype=float)),
                                        "orientation": {"w": 1.0}},
                               "points": _vecs(np.asarray(verts, dtype=float)),
                               "indices": np.asarray(faces, dtype=int).ravel().tolist(),
                               "color": dict(zip("rgba", rgba, strict=True))}],
            })  # fmt: skip
        self._write("/uuvtransport/scene", t, SceneUpdate(entities=entities), keep=True)

    def scene_cables(self, t: float, *, tow: np.ndarray, hook: np.ndarray, rgba: np.ndarray) -> None:
        """`/uuvtransport/scene`: the four cables as line segments, (4, 3) ends in m and (4, 4) colours."""
        pts = np.empty((2 * len(tow), 3))
        pts[0::2], pts[1::2] = tow, hook

        def make() -> tuple[Any, Any, Any]:
            msg = SceneUpdate(entities=[{  # type: ignore[list-item]  # protobuf takes dict initialisers
                "frame_id": "world", "id": "cables", "frame_locked": False,
                "lines": [{"type": LinePrimitive.Type.LINE_LIST, "pose": {"orientation": {"w": 1.0}},
                           "thickness": 0.02, "points": [{}] * len(pts), "colors": [{}] * len(pts)}],
            }])  # fmt: skip
            return msg, msg.entities[0], msg.entities[0].lines[0]

        msg, entity, line = self._template(("/uuvtransport/scene", len(pts)), make)
        _set_stamp(entity.timestamp, t)
        _set_vecs(line.points, pts)
        for c, (r, g, b, a) in zip(line.colors, np.repeat(rgba, 2, axis=0).tolist(), strict=True):
            c.r, c.g, c.b, c.a = r, g, b, a
        self._write("/uuvtransport/scene", t, msg)

    def frame_layout(
        self, n_edges: int, edges: np.ndarray, names: Sequence[str], has: tuple[bool, bool, bool]
    ) -> FrameLayout:
        """Set up the per-tick topics for bulk writing (`write_frame`): m = n_edges edges (their node
        pairs `edges`), the obstacles `names`, and which of ϕ̂, ‖Ŵ‖ and τ̂_w the control carries; the
        layout of the values each `write_frame` takes."""
        key = (n_edges, np.asarray(edges).tobytes(), tuple(names), tuple(has))
        fp = self._frame_programs.get(key)
        if fp is None:
            layout = FrameLayout(N_VEHICLES, len(self._frames), n_edges, len(names))
            fp = self._frame_programs[key] = _FramePrograms(self, layout, self._frames, edges, names, has)
        self._frame = fp
        return fp.layout

    def write_frame(self, t: float, vals: np.ndarray) -> None:
        """A log tick's state, formation, cables, control, obstacles (if any), /tf and the scene's
        cables, all at time t, s, from `vals` (laid out as `frame_layout` said): the same messages,
        byte for byte, as `tf`, `state`, ... `scene_cables` write one by one."""
        fp = self._frame
        assert fp is not None, "call frame_layout first"
        ns = int(round(t * 1e9))
        fp.ivals[0], fp.ivals[1] = divmod(ns, 1_000_000_000)
        f = self._file
        f.reserve(fp.max_bytes, len(fp.channels))
        cb = f.chunk
        start, n0 = int(cb.used[0]), int(cb.n_index[0])
        args = (cb, fp.channels, fp.codes, fp.code_at, fp.consts, fp.const_at, vals, fp.ivals, ns, fp.scratch)
        if fp.append is None:
            fp.append = bound(append_frame, *args)
        fp.append(*args)
        if self._live is not None:
            for k in range(len(fp.channels)):
                a = int(cb.entries[n0 + k, 2])
                b = int(cb.entries[n0 + k + 1, 2]) if k + 1 < len(fp.channels) else int(cb.used[0])
                self._live.publish(fp.topics[k], ns, cb.data[a + 31 : b].tobytes(), False)
        del start
        f.maybe_close_chunk()

    def navigation(
        self,
        t: float,
        *,
        hand: np.ndarray,
        body: np.ndarray,
        payload: np.ndarray,
        payload_velocity: np.ndarray,
        hand_velocity: np.ndarray,
        pitch: np.ndarray,
        heading: np.ndarray,
        roll: np.ndarray,
        position_std: np.ndarray,
        heading_std: np.ndarray,
        payload_std: float,
        position_error: np.ndarray,
        heading_error: np.ndarray,
        payload_error: float,
        cable_tension: np.ndarray | None,
        thrust: np.ndarray | None,
        energy_wh: np.ndarray | None,
    ) -> None:
        """`/uuvtransport/navigation`: the fleet's estimate (positions m, velocities m/s, angles rad), the
        filter's stds, its errors against the truth, the load cells N, the thrusters' τ̄ and W·h
        (a None field is left out)."""
        m = SENSING_MESSAGES["Navigation"]()
        m.t = t
        for name, a in (("hand", hand), ("body", body), ("hand_velocity", hand_velocity)):
            _add_vecs(getattr(m, name), a)
        _set_vec(m.payload, np.asarray(payload))
        _set_vec(m.payload_velocity, np.asarray(payload_velocity))
        m.pitch[:] = np.asarray(pitch).tolist()
        m.heading[:] = np.asarray(heading).tolist()
        m.roll[:] = np.asarray(roll).tolist()
        m.position_std[:] = np.asarray(position_std).tolist()
        m.heading_std[:] = np.asarray(heading_std).tolist()
        m.payload_std = float(payload_std)
        m.position_error[:] = np.asarray(position_error).tolist()
        m.heading_error[:] = np.asarray(heading_error).tolist()
        m.payload_error = float(payload_error)
        if cable_tension is not None:
            m.cable_tension[:] = np.asarray(cable_tension).tolist()
        if thrust is not None:
            _add_vecs(m.thrust, thrust)
        if energy_wh is not None:
            m.energy_wh[:] = np.asarray(energy_wh).tolist()
        self._write("/uuvtransport/navigation", t, m)

    def links(
        self, t: float, *, hand: np.ndarray, age: np.ndarray, sent: int, delivered: int, lost: int
    ) -> None:
        """`/uuvtransport/links`: per receiver i, hand[i] (5, 3) m, the nodes' positions as it knows them,
        and age[i] (5,) s, how old each is; the network's packet counts so far."""
        m = SENSING_MESSAGES["Links"](sent=int(sent), delivered=int(delivered), lost=int(lost))
        m.t = t
        for i in range(len(hand)):
            v = m.views.add(receiver=i)
            _add_vecs(v.hand, hand[i])
            v.age[:] = np.asarray(age[i]).tolist()
        self._write("/uuvtransport/links", t, m)

    def event(self, t: float, message: str, level: str = "info", name: str = "uuvtransport") -> None:
        """`/uuvtransport/events`: a `foxglove.Log` line."""
        self._write(
            "/uuvtransport/events",
            t,
            Log(timestamp=_stamp(t), level=LOG_LEVEL[level], message=message, name=name),
        )

    def close(self, summary: dict[str, Any] | None = None) -> None:
        """Write the `summary` metadata record, the index and the footer; idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if summary is not None:
                self._file.add_metadata("summary", {"json": json.dumps(summary, default=float)})
            self._file.finish()
        finally:
            if self._own_stream:
                self._stream.close()
            else:
                self._stream.flush()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class SensingRecord:
    """A run's sensing channels read back (T = logged ticks with sensing; units as in the writer).

    Attributes:
        t: (T,) s. hand, body, hand_velocity: (T, 4, 3) the estimate, m and m/s. payload,
        payload_velocity: (T, 3). pitch, heading, roll: (T, 4) rad. position_std, heading_std: (T, 4) m, rad;
        payload_std: (T,) m. position_error, heading_error: (T, 4) m, rad (against the truth);
        payload_error: (T,) m. cable_tension: (T, 4) N or None (no load cells). thrust: (T, 4, 3) or None
        (no thrusters). energy_wh: (T, 4) W·h so far, or None.
        link_t: (L,) s; link_hand: (L, 4, 5, 3) m, what each vehicle knows of each node; link_age: (L, 4, 5)
        s; sent, delivered, lost: (L,) packet counts so far (all empty without links).
    """

    t: np.ndarray
    hand: np.ndarray
    body: np.ndarray
    hand_velocity: np.ndarray
    payload: np.ndarray
    payload_velocity: np.ndarray
    pitch: np.ndarray
    heading: np.ndarray
    roll: np.ndarray
    position_std: np.ndarray
    heading_std: np.ndarray
    payload_std: np.ndarray
    position_error: np.ndarray
    heading_error: np.ndarray
    payload_error: np.ndarray
    cable_tension: np.ndarray | None
    thrust: np.ndarray | None
    energy_wh: np.ndarray | None
    link_t: np.ndarray
    link_hand: np.ndarray
    link_age: np.ndarray
    sent: np.ndarray
    delivered: np.ndarray
    lost: np.ndarray


def _sensing_record(topics: dict[str, list[Any]]) -> SensingRecord | None:
    nv = [p for _, p in topics.get("/uuvtransport/navigation", [])]
    li = [p for _, p in topics.get("/uuvtransport/links", [])]
    if not nv and not li:
        return None

    def a(rows: list[Any], fill: tuple[int, ...]) -> np.ndarray:
        x = np.asarray(rows, dtype=float)
        return x.reshape((len(rows), *fill)) if len(rows) else np.zeros((0, *fill))

    def opt(name: str, fill: tuple[int, ...], vec: bool = False) -> np.ndarray | None:
        if not nv or not all(len(getattr(m, name)) for m in nv):
            return None
        return a([_xyz(getattr(m, name)) if vec else list(getattr(m, name)) for m in nv], fill)

    return SensingRecord(
        t=np.array([m.t for m in nv]),
        hand=a([_xyz(m.hand) for m in nv], (4, 3)),
        body=a([_xyz(m.body) for m in nv], (4, 3)),
        hand_velocity=a([_xyz(m.hand_velocity) for m in nv], (4, 3)),
        payload=a([[m.payload.x, m.payload.y, m.payload.z] for m in nv], (3,)),
        payload_velocity=a([_xyz([m.payload_velocity])[0] for m in nv], (3,)),
        pitch=a([list(m.pitch) for m in nv], (4,)),
        heading=a([list(m.heading) for m in nv], (4,)),
        roll=a([list(m.roll) for m in nv], (4,)),
        position_std=a([list(m.position_std) for m in nv], (4,)),
        heading_std=a([list(m.heading_std) for m in nv], (4,)),
        payload_std=np.array([m.payload_std for m in nv]),
        position_error=a([list(m.position_error) for m in nv], (4,)),
        heading_error=a([list(m.heading_error) for m in nv], (4,)),
        payload_error=np.array([m.payload_error for m in nv]),
        cable_tension=opt("cable_tension", (4,)),
        thrust=opt("thrust", (4, 3), vec=True),
        energy_wh=opt("energy_wh", (4,)),
        link_t=np.array([m.t for m in li]),
        link_hand=a([[_xyz(v.hand) for v in m.views] for m in li], (4, 5, 3)),
        link_age=a([[list(v.age) for v in m.views] for m in li], (4, 5)),
        sent=np.array([m.sent for m in li], dtype=np.int64),
        delivered=np.array([m.delivered for m in li], dtype=np.int64),
        lost=np.array([m.lost for m in li], dtype=np.int64),
    )


@dataclass(frozen=True)
class RunRecord:
    """A run's log read back into arrays (T = logged ticks, k = obstacles). Units as in the writer.

    Attributes:
        t: (T,) s. hand, body: (T, 4, 3) m. body_quat: (T, 4, 4) (w, x, y, z) from /tf.
        payload: (T, 3) node position m; payload_body: (T, 3) and payload_quat (T, 4) from /tf.
        payload_velocity: (T, 3) m/s. waypoint, waypoint_velocity: (T, 3).
        pitch, heading, roll: (T, 4) rad. swing_deg: (T,). current: (T, 3) m/s.
        edges: (m, 2). desired, actual, error: (T, m) m. scale: (T,).
        tension, length, rest_length: (T, 4) N, m. taut, broken: (T, 4) bool.
        peak_tension: (T, 4) N, the largest tension since the previous logged tick (every physics
        step), or None for a log without it.
        tau_bar, tau_hand: (T, 4, 3). phi_hat: (T, 4, 12) or None. w_hat_norm: (T, 4) or None.
        disturbance_estimate, disturbance_true: (T, 4, 3) or None.
        obstacle_names: k names. obstacle_center, obstacle_velocity: (T, k, 3); obstacle_size,
        obstacle_exponents: (k, 3).
        events: (time s, level name, message) in log order.
        metadata: the MCAP metadata records by name (run, scenario, summary).
        sensing: the sensing channels (`SensingRecord`), or None for a run with sensing off.
    """

    t: np.ndarray
    hand: np.ndarray
    body: np.ndarray
    body_quat: np.ndarray
    payload: np.ndarray
    payload_body: np.ndarray
    payload_quat: np.ndarray
    payload_velocity: np.ndarray
    waypoint: np.ndarray
    waypoint_velocity: np.ndarray
    pitch: np.ndarray
    heading: np.ndarray
    roll: np.ndarray
    swing_deg: np.ndarray
    current: np.ndarray
    edges: np.ndarray
    desired: np.ndarray
    actual: np.ndarray
    error: np.ndarray
    scale: np.ndarray
    tension: np.ndarray
    length: np.ndarray
    rest_length: np.ndarray
    taut: np.ndarray
    broken: np.ndarray
    peak_tension: np.ndarray | None
    tau_bar: np.ndarray
    tau_hand: np.ndarray
    phi_hat: np.ndarray | None
    w_hat_norm: np.ndarray | None
    disturbance_estimate: np.ndarray | None
    disturbance_true: np.ndarray | None
    obstacle_names: list[str]
    obstacle_center: np.ndarray
    obstacle_velocity: np.ndarray
    obstacle_size: np.ndarray
    obstacle_exponents: np.ndarray
    events: list[tuple[float, str, str]]
    metadata: dict[str, dict[str, str]]
    sensing: SensingRecord | None = None

    @property
    def summary(self) -> dict[str, Any]:
        """The run's summary (summary.json as stored in the log), or {} if the run never closed it."""
        s = self.metadata.get("summary", {}).get("json")
        return json.loads(s) if s else {}


def _xyz(vs: Any) -> list[list[float]]:
    return [[v.x, v.y, v.z] for v in vs]


def read_run(path: str | Path) -> RunRecord:
    """Read a run.mcap written by `RunLog` into arrays, with the standard protobuf decoder.

    Raises:
        ValueError: if the file is not a readable MCAP, lacks the state topic, or a channel's
            messages do not decode as its schema says (one line, naming the path once).
    """
    from google.protobuf.message import DecodeError
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    every = {**TOPICS, **SENSING_TOPICS}
    topics: dict[str, list[Any]] = {k: [] for k in every}
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            for schema, channel, message in reader.iter_messages(topics=list(every), log_time_order=True):
                want = every[channel.topic].DESCRIPTOR.full_name
                if schema is None or schema.name != want:
                    got = schema.name if schema is not None else "no schema"
                    raise ValueError(f"channel {channel.topic} carries {got!r}, expected {want!r}")
                if schema.id not in decoders:
                    decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
                    if decoders[schema.id] is None:
                        enc = channel.message_encoding
                        raise ValueError(f"channel {channel.topic} is not protobuf ({enc!r})")
                try:
                    proto = decoders[schema.id](message.data)
                except DecodeError as exc:  # a channel whose bytes are not its schema's message
                    raise ValueError(f"channel {channel.topic}: {exc}") from None
                topics[channel.topic].append((message.log_time, proto))
    except (McapError, OSError, ValueError, EOFError, DecodeError) as exc:
        raise ValueError(f"{path}: cannot read as an MCAP run log ({_one_line(exc)})") from None
    try:
        return _record(topics, meta, path)
    except (AttributeError, TypeError, IndexError, ValueError) as exc:  # messages not as RunLog writes them
        raise ValueError(f"{path}: not a run log as uuvtransport writes it ({_one_line(exc)})") from None


def _one_line(exc: BaseException) -> str:
    """An exception's message as one line, cut to 200 characters."""
    msg = " ".join(str(exc).split()) or exc.__class__.__name__
    return msg if len(msg) <= 200 else msg[:197] + "..."


def _record(topics: dict[str, list[Any]], meta: dict[str, dict[str, str]], path: str | Path) -> RunRecord:
    """The decoded messages by topic as a `RunRecord`."""
    st = [p for _, p in topics["/uuvtransport/state"]]
    if not st:
        raise ValueError("no /uuvtransport/state messages")
    T = len(st)

    def arr(rows: list[Any], fill: tuple[int, ...]) -> np.ndarray:
        a = np.asarray(rows, dtype=float)
        return a.reshape((len(rows), *fill)) if len(rows) else np.zeros((0, *fill))

    tf = [p for _, p in topics["/tf"]][:T]
    pos_tf = [[[tr.translation.x, tr.translation.y, tr.translation.z] for tr in m.transforms] for m in tf]
    quat_tf = [
        [[tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z] for tr in m.transforms] for m in tf
    ]
    fo = [p for _, p in topics["/uuvtransport/formation"]][:T]
    ca = [p for _, p in topics["/uuvtransport/cables"]][:T]
    co = [p for _, p in topics["/uuvtransport/control"]][:T]
    ob = [p for _, p in topics["/uuvtransport/obstacles"]][:T]
    has_phi = bool(co) and len(co[0].phi_hat) > 0
    has_w = bool(co) and len(co[0].w_hat_norm) > 0
    has_est = bool(co) and len(co[0].disturbance_estimate) > 0
    has_true = bool(co) and len(co[0].disturbance_true) > 0
    names = [o.name for o in ob[0].obstacles] if ob else []
    k = len(names)
    levels = {v: k_ for k_, v in LOG_LEVEL.items()}
    return RunRecord(
        t=np.array([m.t for m in st]),
        hand=arr([_xyz(m.hand) for m in st], (4, 3)),
        body=arr([_xyz(m.body) for m in st], (4, 3)),
        body_quat=arr([q[:4] for q in quat_tf], (4, 4)),
        payload=arr([[m.payload.x, m.payload.y, m.payload.z] for m in st], (3,)),
        payload_body=arr([p[4] for p in pos_tf], (3,)),
        payload_quat=arr([q[4] for q in quat_tf], (4,)),
        payload_velocity=arr(
            [[m.payload_velocity.x, m.payload_velocity.y, m.payload_velocity.z] for m in st], (3,)
        ),
        waypoint=arr([[m.waypoint.x, m.waypoint.y, m.waypoint.z] for m in st], (3,)),
        waypoint_velocity=arr(
            [[m.waypoint_velocity.x, m.waypoint_velocity.y, m.waypoint_velocity.z] for m in st], (3,)
        ),
        pitch=arr([list(m.pitch) for m in st], (4,)),
        heading=arr([list(m.heading) for m in st], (4,)),
        roll=arr([list(m.roll) for m in st], (4,)),
        swing_deg=np.array([m.payload_swing_deg for m in st]),
        current=arr([[m.current.x, m.current.y, m.current.z] for m in st], (3,)),
        edges=np.array([[e.i, e.j] for e in fo[0].edges], dtype=int) if fo else np.zeros((0, 2), int),
        desired=np.array([list(m.desired) for m in fo]),
        actual=np.array([list(m.actual) for m in fo]),
        error=np.array([list(m.error) for m in fo]),
        scale=np.array([m.scale for m in fo]),
        tension=np.array([list(m.tension) for m in ca]),
        length=np.array([list(m.length) for m in ca]),
        rest_length=np.array([list(m.rest_length) for m in ca]),
        taut=np.array([list(m.taut) for m in ca], dtype=bool),
        broken=np.array([list(m.broken) for m in ca], dtype=bool),
        peak_tension=(
            np.array([list(m.peak_tension) for m in ca])
            if ca and all(len(m.peak_tension) for m in ca)
            else None
        ),
        tau_bar=arr([_xyz(m.tau_bar) for m in co], (4, 3)),
        tau_hand=arr([_xyz(m.tau_hand) for m in co], (4, 3)),
        phi_hat=arr([[list(v.values) for v in m.phi_hat] for m in co], (4, 12)) if has_phi else None,
        w_hat_norm=arr([list(m.w_hat_norm) for m in co], (4,)) if has_w else None,
        disturbance_estimate=arr([_xyz(m.disturbance_estimate) for m in co], (4, 3)) if has_est else None,
        disturbance_true=arr([_xyz(m.disturbance_true) for m in co], (4, 3)) if has_true else None,
        obstacle_names=names,
        obstacle_center=arr([_xyz([o.center for o in m.obstacles]) for m in ob], (k, 3)),
        obstacle_velocity=arr([_xyz([o.velocity for o in m.obstacles]) for m in ob], (k, 3)),
        obstacle_size=np.array(_xyz([o.size for o in ob[0].obstacles])).reshape(k, 3)
        if ob
        else np.zeros((0, 3)),
        obstacle_exponents=(
            np.array(_xyz([o.exponents for o in ob[0].obstacles])).reshape(k, 3) if ob else np.zeros((0, 3))
        ),
        events=[
            (lt / 1e9, levels.get(p.level, str(p.level)), p.message)
            for lt, p in topics["/uuvtransport/events"]
        ],
        metadata=meta,
        sensing=_sensing_record(topics),
    )
