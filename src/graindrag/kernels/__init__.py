"""Numba kernels: plain arrays in and out, no Python objects.

Everything here is compiled with ``cache=True``. The orchestration layer
(:mod:`graindrag.simulation`) owns the arrays and calls these functions.
"""
