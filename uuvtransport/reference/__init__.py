"""The paper's equations, readable and slow: the kernels' test oracle."""
