"""Plain-numpy, readable equations: the oracle the compiled kernels are tested against."""
