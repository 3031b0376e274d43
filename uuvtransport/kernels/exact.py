"""Compiled arithmetic that gives, bit for bit, what the Python-level code it replaces computed.

The compiled tick (`kernels.tick`) runs steps that used to be Python and numpy around the kernels. A
closed loop amplifies a last-bit difference: a law whose matrix products were summed in another
order ran single_lift 200 s to a control effort 1e-5 apart and one slack event fewer (docs/
performance.md). So where the old code's arithmetic was not plain IEEE operations in the order
written, these reproduce the routine it called:

- `dot3`: numpy's `a.dot(b)` of two 3-vectors, which calls OpenBLAS's ddot; its short-vector loop
  `dot += x[i]·y[i]` is compiled with fused multiply-adds, so it is a chain of FMAs from 0;
- `dist3`: CPython's `math.dist` of two 3-vectors (Modules/mathmodule.c, `vector_norm`: scaled,
  error-free squares with a compensated sum and one correction step), equal to it for every input
  but coordinates below 1e-307 (subnormal), where it may differ in the last bit;
- `pow_rt`: C's `pow`, which CPython's `x ** y` calls for floats and which is not `x * x` for y = 2
  in about 1 case in 1,200 (glibc's pow is not correctly rounded); the exponent must come from
  memory (an array), because LLVM turns a constant `pow(x, 2.0)` into `x * x`.

`fma` is the hardware fused multiply-add (LLVM's `llvm.fma`); under NUMBA_DISABLE_JIT=1 it is the
same correctly rounded operation computed exactly in rationals (slow, for a debugger). Tests hold
each to the routine it reproduces on random inputs (tests/test_tick.py).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numba import config, njit, types
from numba.extending import intrinsic

__all__ = ["fma", "dot3", "dist3", "pow_rt"]

_DBL_MIN = 2.2250738585072014e-308
_TWO54 = 18014398509481984.0  # 2**54: lifts a subnormal into the normal range for frexp


def _fma_exact(a: float, b: float, c: float) -> float:
    """a·b + c rounded once (the plain-Python fma for NUMBA_DISABLE_JIT=1)."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c
    r = Fraction(a) * Fraction(b) + Fraction(c)
    if r == 0:
        # IEEE: an exact zero sum is +0 unless both addends are -0 (round to nearest)
        p = math.copysign(1.0, a) * math.copysign(1.0, b)
        return -0.0 if (p < 0 and math.copysign(1.0, c) < 0) else 0.0
    return float(r)


if config.DISABLE_JIT:  # type: ignore[attr-defined]
    fma = _fma_exact
else:

    @intrinsic
    def fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]  # numba's intrinsic protocol
        """a·b + c with one rounding (LLVM's llvm.fma.f64)."""
        from llvmlite import ir

        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            d = ir.DoubleType()
            fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
            return builder.call(fn, args)

        return sig, codegen


@njit(cache=True)
def dot3(a: np.ndarray, b: np.ndarray) -> float:
    """numpy's a.dot(b) for two (3,) float64 arrays: OpenBLAS's ddot, an FMA chain from 0."""
    s = 0.0
    for i in range(3):
        s = fma(a[i], b[i], s)
    return s


@njit(cache=True)
def _dl_mul(x: float, y: float) -> tuple[float, float]:
    """x·y as an unevaluated sum hi + lo, exactly (Dekker's product; mathmodule.c's dl_mul)."""
    hi = x * y
    return hi, fma(x, y, -hi)


@njit(cache=True)
def dist3(p: np.ndarray, q: np.ndarray) -> float:
    """CPython's math.dist(p, q) for two (3,) points (mathmodule.c: math_dist_impl, vector_norm)."""
    vec = np.empty(3)
    mx = 0.0
    nan = False
    for i in range(3):
        x = abs(p[i] - q[i])
        vec[i] = x
        nan = nan or math.isnan(x)
        if x > mx:
            mx = x
    if math.isinf(mx):
        return mx
    if nan:
        return math.nan
    if mx == 0.0:
        return mx
    if mx < _DBL_MIN:
        _, e = math.frexp(mx * _TWO54)
        e -= 54
    else:
        _, e = math.frexp(mx)
    post = 1.0
    if e < -1023:  # ldexp(1, -e) would overflow: bring the subnormals up first
        for i in range(3):
            vec[i] /= _DBL_MIN
        mx /= _DBL_MIN
        post = _DBL_MIN
        _, e = math.frexp(mx)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for i in range(3):
        x = vec[i] * scale  # lossless scaling
        hi, lo = _dl_mul(x, x)  # lossless squaring
        s = csum + hi  # lossless addition (|csum| ≥ |hi|)
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)  # differential correction
    return post * (h / scale) if post != 1.0 else h / scale


@njit(cache=True)
def pow_rt(x: float, y: float) -> float:
    """C's pow(x, y), as CPython's float `x ** y` computes it; `y` must be read from memory at run time
    (an array element), or LLVM may replace pow(x, 2.0) by x·x."""
    return math.pow(x, y)
