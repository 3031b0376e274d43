"""The paper's equations, readable and slow (plain numpy): the kernels' test oracle."""
