"""The few small matrix products the kernels need, written out in the order OpenBLAS computes them.

The kernels once used numba's `@`, which calls BLAS through SciPy (`scipy.linalg.cython_blas`): each
run's start paid for importing scipy.linalg (~0.3 s of CPU on the reference machine, issue 23). A
plain loop would sum in another order, and the closed loop amplifies a last-bit difference (a law whose
products were summed in another order ran single_lift 200 s to a control effort 1e-5 apart and one
slack event fewer: docs/performance.md), so these loops take the order and the fused multiply-adds of
the OpenBLAS kernels that computed every published figure (OpenBLAS 0.3.31, SkylakeX/Haswell kernels:
dgemm's per-element FMA chain over k; dgemv_t_4.c with its AVX2 4x4 and SSE 4x2/4x1 kernels and the
row tail; dgemv_n_4.c with its 4x4/4x2/4x1 kernels and the row tail). tests/test_blas.py holds each to
numba's `@` (that BLAS) on every shape the kernels use, bit for bit.

Only non-transposed, C-contiguous operands of the shapes the kernels use (at most a few dozen rows).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uuvtransport.kernels.exact import fma

__all__ = ["matmul", "matvec", "vecmat", "matmul_tn"]


@njit(cache=True)
def matmul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out (m, n) = a (m, k) @ b (k, n): dgemm, each element an FMA chain over k from 0."""
    m, k = a.shape
    n = b.shape[1]
    for i in range(m):
        for j in range(n):
            s = 0.0
            for q in range(k):
                s = fma(a[i, q], b[q, j], s)
            out[i, j] = s


@njit(cache=True)
def matmul_tn(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out (m, n) = a.T @ b for a (k, m), b (k, n): dgemm, each element an FMA chain over k from 0."""
    k, m = a.shape
    n = b.shape[1]
    for i in range(m):
        for j in range(n):
            s = 0.0
            for q in range(k):
                s = fma(a[q, i], b[q, j], s)
            out[i, j] = s


@njit(cache=True)
def _dot_t_block(a: np.ndarray, row: int, x: np.ndarray, nb: int) -> float:
    """dgemv_t's AVX2 4x4 kernel for one output over rows 0..nb-1 (nb a multiple of 4): four lanes,
    lane l an FMA chain over rows ≡ l (mod 4), then (l0 + l2) + (l1 + l3)."""
    l0 = l1 = l2 = l3 = 0.0
    for i in range(0, nb, 4):
        l0 = fma(a[row, i], x[i], l0)
        l1 = fma(a[row, i + 1], x[i + 1], l1)
        l2 = fma(a[row, i + 2], x[i + 2], l2)
        l3 = fma(a[row, i + 3], x[i + 3], l3)
    return (l0 + l2) + (l1 + l3)


@njit(cache=True)
def _dot_t_sse(a: np.ndarray, row: int, x: np.ndarray, nb: int) -> float:
    """dgemv_t's SSE 4x1 (and 4x2) kernel for one output over rows 0..nb-1: two 2-wide accumulators of
    products (no FMA), rows 4c, 4c+1 in the first and 4c+2, 4c+3 in the second, then lane sums."""
    a0 = a1 = b0 = b1 = 0.0
    for i in range(0, nb, 4):
        a0 = a0 + a[row, i] * x[i]
        a1 = a1 + a[row, i + 1] * x[i + 1]
        b0 = b0 + a[row, i + 2] * x[i + 2]
        b1 = b1 + a[row, i + 3] * x[i + 3]
    return (a0 + b0) + (a1 + b1)


@njit(cache=True)
def _dot_t_sse2(a: np.ndarray, row: int, x: np.ndarray, nb: int) -> float:
    """dgemv_t's SSE 4x2 kernel for one output: one 2-wide accumulator of products, then its lanes."""
    a0 = a1 = 0.0
    for i in range(0, nb, 2):
        a0 = a0 + a[row, i] * x[i]
        a1 = a1 + a[row, i + 1] * x[i + 1]
    return a0 + a1


@njit(cache=True)
def matvec(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out (n,) = a (n, m) @ x (m,): OpenBLAS's dgemv_t on the transposed (Fortran) view of a C array.

    Rows of the sum come in a block of nb = m − m mod 4 (the kernels by 4, 2 and 1 outputs) and a tail
    of m mod 4, added to each output with FMAs (the tail's C loop, compiled with contraction)."""
    n, m = a.shape
    m3 = m & 3
    nb = m - m3
    n4 = n - (n & 3)
    for j in range(n):
        y = 0.0
        if nb > 0:
            if j < n4:
                y = _dot_t_block(a, j, x, nb)
            elif (n & 2) and j < n4 + 2:
                y = _dot_t_sse2(a, j, x, nb)
            else:
                y = _dot_t_sse(a, j, x, nb)
        # the tail's `y += a0·x0 + a1·x1 + a2·x2`, contracted as fma(a2, x2, fma(a0, x0, a1·x1))
        if m3 == 3:
            y = y + fma(a[j, nb + 2], x[nb + 2], fma(a[j, nb], x[nb], a[j, nb + 1] * x[nb + 1]))
        elif m3 == 2:
            y = y + fma(a[j, nb], x[nb], a[j, nb + 1] * x[nb + 1])
        elif m3 == 1:
            y = fma(a[j, nb], x[nb], y)
        out[j] = y


@njit(cache=True)
def vecmat(x: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
    """out (n,) = x (m,) @ a (m, n), n ≥ 4: OpenBLAS's dgemv_n on the transposed (Fortran) view of a C
    array (for fewer outputs its row tail takes other branches, not written here).

    Outputs 0..n − n mod 4 − 1 run the column kernels: four columns at a time,
    fma(a0, x0, a1·x1) then FMAs of the third and fourth, added to the output; then two (their FMA'd
    pair added), then one (its product added). The last n mod 4 outputs are FMA chains from 0."""
    m, n = a.shape
    nb = n - (n & 3)
    for j in range(n):
        if j < nb:
            y = 0.0
            q = 0
            while q + 4 <= m:
                s = fma(a[q, j], x[q], a[q + 1, j] * x[q + 1])
                s = fma(a[q + 2, j], x[q + 2], s)
                s = fma(a[q + 3, j], x[q + 3], s)
                y = y + s
                q += 4
            if m - q >= 2:
                y = y + fma(a[q, j], x[q], a[q + 1, j] * x[q + 1])
                q += 2
            if m - q == 1:
                y = y + a[q, j] * x[q]
        else:
            y = 0.0
            for q in range(m):
                y = fma(a[q, j], x[q], y)
        out[j] = y
