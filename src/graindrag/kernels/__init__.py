"""Numba kernels: plain arrays in and out, no Python objects.

Everything here is compiled with ``cache=True``. The orchestration layer
(:mod:`graindrag.simulation`) owns the arrays and calls these functions. The per-contact and
per-grain arithmetic (:mod:`.contact`, :mod:`.pair`, :mod:`.walls`, :mod:`.body`,
:mod:`.verlet`) is written once as inlined ``njit`` helpers that the CUDA engine compiles for
the device as well (:mod:`.cuda.device`).

Numba keys a function's cache on its own source file only: after editing a helper module,
delete the ``*.nbi``/``*.nbc`` files under ``src/graindrag/kernels/__pycache__`` (or point
``NUMBA_CACHE_DIR`` elsewhere) so that the engine that inlines it is compiled again.
"""
