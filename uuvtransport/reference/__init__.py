"""The paper's equations, readable and slow (plain numpy): the oracle the compiled kernels are tested against."""
