"""Protobuf messages and MCAP message records written in bulk by numba, for the run log's per-tick topics.

Each per-tick channel's message has a fixed layout for a run (`io.log.RunLog` builds it once from the
schema): a short *program* of instructions that says which field carries which value. `encode` runs a
program over the tick's values and writes the message the way protobuf's own encoder (upb) writes it,
byte for byte: fields in number order, lengths as minimal varints, proto3's implicit presence (a double
whose bits are all zero, or an integer 0, is left out; -0.0 is written), repeated scalars packed,
sub-messages present even when empty, constant parts (strings, enums, fixed edge lists) copied from
bytes that upb made. tests/test_log_fast.py holds the two equal on random values, zeros included.

`append_frame` runs every program of a tick and appends each message as an MCAP Message record
(opcode 0x05: channel u16, sequence u32, log and publish time u64, data) to the open chunk's buffer,
with its message-index entry: what the `mcap` writer's `add_message` does per message in Python, at a
fraction of the cost. `io.log` finishes the chunks (zstd, indexes, summary) with the `mcap` package's
records.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

__all__ = [
    "OP_DOUBLE",
    "OP_PACKED",
    "OP_PACKED_BOOL",
    "OP_VARINT",
    "OP_CONST",
    "OP_BEGIN",
    "OP_END",
    "Program",
    "ChunkBuffer",
    "encode",
    "append_record",
    "append_frame",
    "bound",
]

# instructions: (op, field number, a, b)
OP_DOUBLE = 1  # a double field, value vals[a]; left out if its bits are zero
OP_PACKED = 2  # packed repeated doubles vals[a : a + b]; left out if b == 0
OP_PACKED_BOOL = 3  # packed repeated bools vals[a : a + b] != 0
OP_VARINT = 4  # an int64 field (varint), value ivals[a]; left out if 0
OP_CONST = 5  # constant bytes consts[a : a + b], copied as they are (whole fields, tags included)
OP_BEGIN = 6  # a sub-message field opens (its fields follow, up to the matching OP_END)
OP_END = 7


def bound(kernel: Any, *args: object) -> Any:
    """`kernel`'s compiled entry for the types of `args` (no per-call typing; `kernels.bind`'s twin, which
    this layer may not import); the plain function under NUMBA_DISABLE_JIT=1."""
    if not hasattr(kernel, "compile"):
        return kernel
    from numba import typeof

    return kernel.compile(tuple(typeof(a) for a in args))


class Program:
    """A message layout as instructions (built in Python, once per channel layout).

    Attributes:
        code: (n, 4) int64 instructions (op, field, a, b).
        consts: the constant bytes the OP_CONST instructions point into.
    """

    def __init__(self) -> None:
        self._code: list[tuple[int, int, int, int]] = []
        self._consts = bytearray()

    def double(self, field: int, slot: int) -> None:
        self._code.append((OP_DOUBLE, field, slot, 0))

    def packed(self, field: int, slot: int, n: int) -> None:
        self._code.append((OP_PACKED, field, slot, n))

    def packed_bool(self, field: int, slot: int, n: int) -> None:
        self._code.append((OP_PACKED_BOOL, field, slot, n))

    def varint(self, field: int, slot: int) -> None:
        self._code.append((OP_VARINT, field, slot, 0))

    def const(self, data: bytes) -> None:
        if data:
            self._code.append((OP_CONST, 0, len(self._consts), len(data)))
            self._consts += data

    def begin(self, field: int) -> None:
        self._code.append((OP_BEGIN, field, 0, 0))

    def end(self) -> None:
        self._code.append((OP_END, 0, 0, 0))

    @property
    def code(self) -> np.ndarray:
        return np.array(self._code, dtype=np.int64).reshape(-1, 4)

    @property
    def consts(self) -> np.ndarray:
        return np.frombuffer(bytes(self._consts) or b"\0", dtype=np.uint8).copy()


@njit(cache=True)
def _put_varint_back(out: np.ndarray, pos: int, value: int) -> int:
    """Write the varint of `value` (uint64 two's complement) ending just before `pos`; the new start."""
    v = np.uint64(value)
    n = 1
    w = v >> np.uint64(7)
    while w:
        n += 1
        w >>= np.uint64(7)
    start = pos - n
    for i in range(n):
        byte = v & np.uint64(0x7F)
        v >>= np.uint64(7)
        out[start + i] = np.uint8(byte | np.uint64(0x80)) if i < n - 1 else np.uint8(byte)
    return start


@njit(cache=True)
def _put_bits_back(out: np.ndarray, pos: int, bits: np.uint64) -> int:
    """The 8 little-endian bytes of a double's bits, ending just before `pos`; the new start."""
    start = pos - 8
    for i in range(8):
        out[start + i] = np.uint8((bits >> np.uint64(8 * i)) & np.uint64(0xFF))
    return start


@njit(cache=True)
def encode(
    code: np.ndarray, consts: np.ndarray, vals: np.ndarray, ivals: np.ndarray, scratch: np.ndarray
) -> int:
    """Run a program backwards into the end of `scratch` (as upb writes); the message is
    scratch[start:], and the start is returned."""
    pos = scratch.shape[0]
    ends = np.empty(64, dtype=np.int64)  # the ends of the sub-messages open, innermost last
    depth = 0
    bits = vals.view(np.uint64)  # each double's bits (a zero double is left out; -0.0 is not zero)
    for r in range(code.shape[0] - 1, -1, -1):
        op, field, a, b = code[r, 0], code[r, 1], code[r, 2], code[r, 3]
        if op == OP_END:
            ends[depth] = pos
            depth += 1
        elif op == OP_BEGIN:
            depth -= 1
            pos = _put_varint_back(scratch, pos, ends[depth] - pos)
            pos = _put_varint_back(scratch, pos, (field << 3) | 2)
        elif op == OP_DOUBLE:
            if bits[a] != 0:
                pos = _put_bits_back(scratch, pos, bits[a])
                pos = _put_varint_back(scratch, pos, (field << 3) | 1)
        elif op == OP_PACKED:
            if b > 0:
                for j in range(a + b - 1, a - 1, -1):
                    pos = _put_bits_back(scratch, pos, bits[j])
                pos = _put_varint_back(scratch, pos, 8 * b)
                pos = _put_varint_back(scratch, pos, (field << 3) | 2)
        elif op == OP_PACKED_BOOL:
            if b > 0:
                for j in range(a + b - 1, a - 1, -1):
                    pos -= 1
                    scratch[pos] = 1 if vals[j] != 0.0 else 0
                pos = _put_varint_back(scratch, pos, b)
                pos = _put_varint_back(scratch, pos, (field << 3) | 2)
        elif op == OP_VARINT:
            v = ivals[a]
            if v != 0:
                pos = _put_varint_back(scratch, pos, v)
                pos = _put_varint_back(scratch, pos, field << 3)
        elif op == OP_CONST:
            pos -= b
            for j in range(b):
                scratch[pos + j] = consts[a + j]
    return pos


class ChunkBuffer(NamedTuple):
    """The open MCAP chunk's records and message index (grown by `io.log` before it can overflow).

    Attributes:
        data: (capacity,) uint8, the chunk's uncompressed records; used: (1,) int64 bytes used.
        entries: (n, 3) int64 (channel, log time ns, offset in data) per message; n_index: (1,) int64.
        counts: (channels + 1,) int64 messages per channel id, over the whole file.
        times: (2,) int64 the chunk's first and last log time (-1: no message yet).
    """

    data: np.ndarray
    used: np.ndarray
    entries: np.ndarray
    n_index: np.ndarray
    counts: np.ndarray
    times: np.ndarray


@njit(cache=True)
def _put_le(out: np.ndarray, pos: int, value: int, n: int) -> None:
    v = np.uint64(value)
    for i in range(n):
        out[pos + i] = np.uint8((v >> np.uint64(8 * i)) & np.uint64(0xFF))


@njit(cache=True)
def append_record(cb: ChunkBuffer, channel: int, log_time: int, payload: np.ndarray, start: int) -> None:
    """One Message record (payload[start:] its data, publish time = log time) at the end of the chunk."""
    n = payload.shape[0] - start
    at = cb.used[0]
    d = cb.data
    d[at] = 0x05
    _put_le(d, at + 1, 22 + n, 8)
    _put_le(d, at + 9, channel, 2)
    _put_le(d, at + 11, 0, 4)
    _put_le(d, at + 15, log_time, 8)
    _put_le(d, at + 23, log_time, 8)
    d[at + 31 : at + 31 + n] = payload[start:]
    cb.used[0] = at + 31 + n
    k = cb.n_index[0]
    cb.entries[k, 0] = channel
    cb.entries[k, 1] = log_time
    cb.entries[k, 2] = at
    cb.n_index[0] = k + 1
    cb.counts[channel] += 1
    if cb.times[0] < 0 or log_time < cb.times[0]:
        cb.times[0] = log_time
    if log_time > cb.times[1]:
        cb.times[1] = log_time


@njit(cache=True)
def append_frame(
    cb: ChunkBuffer,
    channels: np.ndarray,
    codes: np.ndarray,
    code_at: np.ndarray,
    consts: np.ndarray,
    const_at: np.ndarray,
    vals: np.ndarray,
    ivals: np.ndarray,
    log_time: int,
    scratch: np.ndarray,
) -> None:
    """Every program of a tick (program p: codes[code_at[p]:code_at[p+1]], its constants from
    const_at[p]) over the tick's values, each message appended as a record on channels[p]."""
    for p in range(channels.shape[0]):
        code = codes[code_at[p] : code_at[p + 1]]
        start = encode(code, consts[const_at[p] :], vals, ivals, scratch)
        append_record(cb, channels[p], log_time, scratch, start)
