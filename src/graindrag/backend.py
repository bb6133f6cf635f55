"""Which engine advances a :class:`~graindrag.simulation.Simulation` (``numerics.backend``).

Both engines take and return the same plain arrays (:func:`graindrag.kernels.engine.advance`),
so the simulation does not care which one drives it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .config import Numerics
from .kernels import engine


def engine_for(numerics: Numerics) -> Callable[..., tuple[int, int, np.ndarray]]:
    """The step kernel of ``numerics.backend``, or a clear error if it cannot run here."""
    if numerics.backend == "cpu":
        return engine.advance
    if getattr(numerics, "far_field", None) == "frozen":
        raise ValueError(
            "numerics.far_field='frozen' is not available with numerics.backend='cuda'; "
            "use numerics.backend='cpu' or the full far field"
        )
    try:
        from numba import cuda

        from .kernels.cuda import advance  # noqa: F401 (checks that the backend imports)
    except ImportError as exc:
        raise ValueError(
            f"numerics.backend='cuda' needs numba-cuda (pip install 'graindrag[cuda]'): {exc}"
        ) from None
    if not cuda.is_available():
        raise ValueError(
            "numerics.backend='cuda' found no usable NVIDIA GPU (numba.cuda.is_available() is "
            "False); use numerics.backend='cpu', or NUMBA_ENABLE_CUDASIM=1 for the simulator"
        )
    from .batch import routed_advance  # alone, or batched with other threads (batch.Broker)

    return routed_advance
