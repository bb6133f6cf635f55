"""Which engine advances a :class:`~graindrag.simulation.Simulation` (``numerics.backend``).

Both engines take and return the same plain arrays (:func:`graindrag.kernels.engine.advance`),
so the simulation does not care which one drives it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .config import Numerics
from .kernels import engine
from .kernels.layout import I_ANGLE, I_OMEGA
from .kernels.motion import MODE_VELOCITY, MP_MODE

if TYPE_CHECKING:
    from .simulation import Simulation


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

    def cuda_advance(dyn, prop, gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt,
                     par, acc, faces, prof, stats, diag, nsteps, init, mpar):  # fmt: skip
        """The CPU engine's signature on the GPU engine: it has no frozen far field (refused
        above) and moves the intruder at its prescribed velocity only (other motion modes
        and a prescribed spin are refused here)."""
        del fz  # all grains move on the GPU
        if int(mpar[MP_MODE]) != MODE_VELOCITY or ist[I_OMEGA] != 0.0 or ist[I_ANGLE] != 0.0:
            raise ValueError(
                "numerics.backend='cuda' supports drag.motion='velocity' without spin or "
                "angle only; use numerics.backend='cpu' for the other motion modes"
            )
        return routed_advance(dyn, prop, gr, frc, ids, ref, pairs, seg, buf, prims, ist, cp,
                              opt, par, acc, faces, prof, stats, diag, nsteps, init)
        # fmt: skip

    return cuda_advance


def cpu_lists(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """A CPU half list ``(pairs, seg)`` of ``sim``'s grains in ITS memory order, for the
    diagnostics (energy, contact numbers, overlaps) of a simulation whose engine keeps its own
    list (the GPU's). Built on a CPU copy (which re-sorts its grains) and mapped back by id;
    all pairs go in the first chunk of ``seg``."""
    from .simulation import Simulation

    numerics = sim.numerics.model_copy(update={"backend": "cpu"})
    twin = Simulation(
        sim.state.copy(), dt=sim.dt, contact=sim.contact, gravity=sim.gravity, width=sim.width,
        numerics=numerics,
    )  # fmt: skip
    twin._advance(0)
    listed = np.concatenate([twin.pairs[:, a:b] for a, b in twin.seg], axis=1)
    where = np.empty(sim.state.n, dtype=np.int64)  # memory index of each id in sim
    where[sim.state.ids] = np.arange(sim.state.n)
    pairs = where[twin.state.ids[listed]].astype(sim.pairs.dtype)
    seg = np.zeros_like(sim.seg)
    seg[:, 0] = seg[:, 1] = pairs.shape[1]
    seg[0, 0] = 0
    return pairs, seg
