"""Advance many :class:`~graindrag.simulation.Simulation` objects at once on the GPU.

:func:`run_batch` packs B simulations (each its own grains, intruder, speed, depth, shape,
dt and step count) into one :class:`graindrag.kernels.cuda.BatchEngine`, advances each by its
own number of steps and calls each one's observers on its own schedule, as
:meth:`Simulation.run` does. A system's result is bitwise the same as running it alone with
``numerics.backend="cuda"`` (tests/cuda). Experimental: tested under the CUDA simulator.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .kernels.layout import OK
from .simulation import Simulation, SimulationBlowup


def _system(sim: Simulation):  # -> SystemArrays (import deferred: needs numba-cuda)
    from .kernels.cuda import SystemArrays

    s = sim.state
    return SystemArrays(
        s.dyn, s.prop, sim.frc, s.ids, sim.prims, sim.ist, sim.cp, sim.opt, sim.par, sim.acc,
        sim.faces, sim.prof, sim.stats, sim.diag,
    )  # fmt: skip


def run_batch(
    sims: Sequence[Simulation], steps: int | Sequence[int]
) -> list[SimulationBlowup | None]:
    """Advance ``sims[k]`` by ``steps[k]`` steps (or all by ``steps``) in one GPU engine.

    Every simulation must have ``numerics.backend == "cuda"``. Returns, per simulation, None
    or the :class:`SimulationBlowup` that stopped it (the others go on to their end).
    """
    sims = list(sims)
    if not sims:
        return []
    counts = np.broadcast_to(np.asarray(steps, dtype=np.int64), (len(sims),)).copy()
    if np.any(counts < 0):
        raise ValueError(f"steps must be >= 0 for every simulation, got {counts.tolist()}")
    for k, sim in enumerate(sims):
        if sim.numerics.backend != "cuda":
            raise ValueError(
                f"run_batch needs numerics.backend='cuda' for every simulation; simulation {k} "
                f"has {sim.numerics.backend!r}"
            )
    from .kernels.cuda import BatchEngine

    end = np.array([sim.step for sim in sims], dtype=np.int64) + counts
    errors: list[SimulationBlowup | None] = [None] * len(sims)
    while True:
        todo = np.zeros(len(sims), dtype=np.int64)
        for k, sim in enumerate(sims):
            if errors[k] is None and sim.step < end[k]:
                target = int(end[k])
                for obs in sim._observers:
                    target = min(target, obs.next_step)
                todo[k] = target - sim.step
        if not todo.any():
            break
        init = np.array([sim._fresh and todo[k] > 0 for k, sim in enumerate(sims)])
        eng = BatchEngine([_system(sim) for sim in sims])
        status, done = eng.advance(todo, init)
        eng.download()
        for k, sim in enumerate(sims):
            if todo[k] == 0:
                continue
            sim._fresh = False
            sim.step += int(done[k])
            sim.time = sim.step * sim.dt
            if status[k] != OK:
                errors[k] = SimulationBlowup(sim._describe_failure(int(status[k])))
                continue
            for obs in sim._observers:
                if obs.next_step == sim.step:
                    obs.callback(sim)
                    obs.next_step += obs.every
    return errors
