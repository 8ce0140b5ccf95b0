"""The coupled simulator: the reduced structure and the particle beds advanced together
(the paper's Eqs. 4-6), its numba kernels and its energy ledger."""
