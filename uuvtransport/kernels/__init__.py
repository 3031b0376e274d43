"""The compiled hot path (numba): one production implementation per equation."""
