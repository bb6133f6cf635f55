"""Experimental batched GPU backend (numba-cuda), tested under the CUDA simulator only.

``numerics.backend = "cuda"`` makes :class:`graindrag.simulation.Simulation` call
:func:`advance` instead of :func:`graindrag.kernels.engine.advance`;
:class:`BatchEngine` advances many independent systems at once (see :mod:`graindrag.batch`).
Needs the ``cuda`` extra (``pip install graindrag[cuda]``) and an NVIDIA GPU, or
``NUMBA_ENABLE_CUDASIM=1`` (set before numba.cuda is first imported) for the simulator.
"""

from __future__ import annotations

from .engine import BatchEngine, SystemArrays, advance

__all__ = ["BatchEngine", "SystemArrays", "advance"]
