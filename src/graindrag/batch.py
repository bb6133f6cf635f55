"""Advance many :class:`~graindrag.simulation.Simulation` objects at once on the GPU.

:func:`run_batch` packs B simulations (each its own grains, intruder, speed, depth, shape,
dt and step count) into one :class:`graindrag.kernels.cuda.BatchEngine`, advances each by its
own number of steps and calls each one's observers on its own schedule, as
:meth:`Simulation.run` does. A system's result is bitwise the same as running it alone with
``numerics.backend="cuda"`` (tests/cuda). Experimental: tested under the CUDA simulator.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .kernels.layout import OK
from .kernels.system import SystemArrays
from .simulation import Simulation, SimulationBlowup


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
        eng = BatchEngine([sim.arrays() for sim in sims])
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


# ------------------------------------------------------------------ lockstep batching of threads
class Broker:
    """Gathers the engine calls of several threads and runs them as one GPU batch.

    Each thread runs ordinary code (a whole :class:`~graindrag.experiment.DragExperiment`,
    say) after :meth:`join`; every ``numerics.backend="cuda"`` simulation advance it makes
    waits until every joined thread has one pending, and then all of them run in one
    :class:`~graindrag.kernels.cuda.BatchEngine` call. A thread calls :meth:`leave` when it is
    done, so the others no longer wait for it. Each system's result is bitwise that of the
    same call alone; only the threads' progress is in lockstep.
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._live = 0
        self._reserved = 0
        self._pending: list[_Request] = []
        self.batches = 0  # engine calls made (for tests and reports)
        self.largest = 0  # most systems in one call

    def reserve(self, n: int) -> None:
        """Hold ``n`` places for threads about to :meth:`join`, so that the first engine call
        waits for them too (else the first threads to start would go alone)."""
        with self._cond:
            self._live += n
            self._reserved += n

    def join(self) -> None:
        """The calling thread takes part: its cuda advances go through this broker."""
        with self._cond:
            if self._reserved > 0:
                self._reserved -= 1
            else:
                self._live += 1
        _ROUTE.broker = self

    def leave(self) -> None:
        """The calling thread is done; pending calls of the others may now run."""
        _ROUTE.broker = None
        with self._cond:
            self._live -= 1
            self._run_if_complete()

    def advance(
        self, arrays: SystemArrays, nsteps: int, init: bool
    ) -> tuple[int, int, np.ndarray]:
        """:func:`graindrag.kernels.cuda.advance`, batched with the other threads' calls."""
        req = _Request(arrays, int(nsteps), bool(init))
        with self._cond:
            self._pending.append(req)
            self._run_if_complete()
            while not req.finished:
                self._cond.wait()
        if req.error is not None:
            raise req.error
        assert req.result is not None  # a finished request without error has its result
        return req.result

    def _run_if_complete(self) -> None:
        if not self._pending or len(self._pending) < self._live:
            return
        batch, self._pending = self._pending, []
        try:
            from .kernels.cuda import BatchEngine

            eng = BatchEngine([r.arrays for r in batch])
            status, done = eng.advance(
                np.array([r.nsteps for r in batch]), np.array([r.init for r in batch])
            )
            eng.download()
            for k, r in enumerate(batch):
                r.result = (int(status[k]), int(done[k]), r.arrays.pairs)
            self.batches += 1
            self.largest = max(self.largest, len(batch))
        except BaseException as exc:  # every waiting thread gets the error
            for r in batch:
                r.error = exc
        for r in batch:
            r.finished = True
        self._cond.notify_all()


@dataclass
class _Request:
    arrays: SystemArrays
    nsteps: int
    init: bool
    finished: bool = False
    result: tuple[int, int, np.ndarray] | None = None
    error: BaseException | None = None


_ROUTE = threading.local()


def routed_advance(arrays: SystemArrays, nsteps: int, init: bool) -> tuple[int, int, np.ndarray]:
    """The cuda engine call of a Simulation: through the thread's :class:`Broker` if it joined
    one, else alone."""
    broker = getattr(_ROUTE, "broker", None)
    if broker is not None:
        return broker.advance(arrays, nsteps, init)
    from .kernels.cuda import advance

    return advance(arrays, nsteps, init)
