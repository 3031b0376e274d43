"""The kernels' matrix products (kernels/blas.py) against the BLAS that numba's `@` calls, bit for bit.

Independent: numba's `@` calls OpenBLAS through SciPy (dgemm, dgemv), compiled C and assembly that
share no code with the loops; every shape the kernels use is covered (the law's rigidity matrix and
Gram matrix for 1 to 9 edges, its orientation fit, the cable lines' 3 × 3 blocks), with values of
many magnitudes. Where OpenBLAS picks other kernels (another CPU family), the loops keep the order
they were written for, and this test says so.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from uuvtransport.kernels.blas import matmul, matmul_tn, matvec, vecmat


@njit
def _mm(a, b):
    return a @ b


@njit
def _mtn(a, b):
    return a.T @ b


def _random(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal(shape) * 10.0 ** rng.integers(-3, 4, shape)


@pytest.mark.parametrize("m,k", [(m, k) for m in range(1, 10) for k in range(1, 10)] + [(15, 9), (9, 15)])
def test_matvec_is_blas_gemv(m, k):
    rng = np.random.default_rng(m * 100 + k)
    for _ in range(40):
        a, x = _random(rng, (m, k)), _random(rng, k)
        out = np.empty(m)
        matvec(a, x, out)
        np.testing.assert_array_equal(out, _mm(a, x))


@pytest.mark.parametrize("m,n", [(m, n) for m in range(1, 10) for n in (4, 5, 6, 7, 8, 15)])
def test_vecmat_is_blas_gemv(m, n):
    """vecmat for n ≥ 4 outputs (the law's Rᵀz: n = 15); below that OpenBLAS takes other branches."""
    rng = np.random.default_rng(m * 100 + n)
    for _ in range(40):
        a, z = _random(rng, (m, n)), _random(rng, m)
        out = np.empty(n)
        vecmat(z, a, out)
        np.testing.assert_array_equal(out, _mm(z, a))


@pytest.mark.parametrize("m,k,n", [(m, 15, m) for m in range(1, 10)] + [(3, 3, 3), (3, 3, 4), (3, 5, 3)])
def test_matmul_is_blas_gemm(m, k, n):
    rng = np.random.default_rng(m * 7 + k + n)
    for _ in range(40):
        a, b = _random(rng, (m, k)), _random(rng, (k, n))
        out = np.empty((m, n))
        matmul(a, b, out)
        np.testing.assert_array_equal(out, _mm(a, b))
        r = _random(rng, (k, m))
        out = np.empty((m, n))
        matmul_tn(r, b, out)
        np.testing.assert_array_equal(out, _mtn(r, b))
        # the Gram matrix R Rᵀ, as the law forms it
        g = np.empty((m, m))
        matmul(a, np.ascontiguousarray(a.T), g)
        np.testing.assert_array_equal(g, _mm(a, a.T))
