"""The step loop's guards: checkpoints on a cadence and on SIGTERM/SIGINT, the run's clocks
summed over the processes that ran it, and the early end of a run.

:class:`~graindrag.experiment.base.Experiment` attaches a :class:`_Checkpointer` after the
recorders and the protocol's watchers, so a checkpoint holds every sample up to its step; a
resumed run rebuilds them from it and continues bit for bit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..checkpoint import CheckpointError, checkpoint_path, load_checkpoint, save_checkpoint
from ..config import RunConfig
from ..simulation import Simulation


class RunInterrupted(RuntimeError):
    """SIGTERM/SIGINT stopped a run; the message says where its checkpoint is."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum


class StopRun(Exception):
    """Raised by a protocol's watcher to end the step loop early (the run is complete)."""


def has_state(obj: object) -> bool:
    """Whether ``obj`` keeps state across samples (a ``state_dict`` method) to checkpoint."""
    return callable(getattr(obj, "state_dict", None))


_CLOCKS = ("wall", "cpu", "wall_drag", "cpu_drag")


class _RunClock:
    """Wall and CPU seconds of a run, in all and in the step loop, summed over the processes
    that ran it: a run resumed from a checkpoint continues the totals the checkpoint saved,
    so its ``cpu_s``, ``wall_s`` and particle-steps per second count the whole run."""

    def __init__(self) -> None:
        self.before = dict.fromkeys(_CLOCKS, 0.0)
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()
        self.drag0: tuple[float, float] | None = None
        self.drag_done: tuple[float, float] | None = None

    def carry(self, saved: dict[str, Any] | None) -> None:
        """Add the totals of the processes before this one (a checkpoint's ``spent``)."""
        for key in _CLOCKS:
            self.before[key] = float((saved or {}).get(key, 0.0))

    def start_drag(self) -> None:
        self.drag0 = (time.perf_counter(), time.process_time())

    def stop_drag(self) -> None:
        self.drag_done = self._drag_now()

    def _drag_now(self) -> tuple[float, float]:
        if self.drag0 is None:
            return (0.0, 0.0)
        return (time.perf_counter() - self.drag0[0], time.process_time() - self.drag0[1])

    def totals(self) -> dict[str, float]:
        """Seconds so far: ``wall``, ``cpu``, ``wall_drag``, ``cpu_drag`` (the loop's)."""
        drag = self.drag_done if self.drag_done is not None else self._drag_now()
        now = (time.perf_counter() - self.wall0, time.process_time() - self.cpu0, *drag)
        return {key: self.before[key] + t for key, t in zip(_CLOCKS, now, strict=True)}


class _Checkpointer:
    """Observer writing checkpoints on a step or wall-time cadence and on SIGTERM/SIGINT.

    A checkpoint holds the configuration (``config``, and ``protocol``: the protocol's own
    parameters), the intruder's prims, the plan, the state of every stateful recorder and
    watcher, the Simulation's state and the clocks.
    """

    def __init__(
        self,
        path: Path | None,
        plan: dict[str, Any],
        recorders: Mapping[str, Any],
        config_text: str,
        every_steps: int | None,
        every_wall: float | None,
        *,
        outline: np.ndarray | None = None,
        clock: _RunClock | None = None,
        protocol: dict[str, Any] | None = None,
        watchers: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = path
        self.plan = plan
        self.recorders = recorders
        self.config_text = config_text
        self.every_steps = every_steps
        self.every_wall = every_wall
        self.last_step: int | None = None
        self.last_wall = time.monotonic()
        self.signum: int | None = None
        self.outline = outline  # the intruder's prims, checked on resume
        self.clock = clock
        self.protocol = protocol
        self.watchers = watchers or {}

    def write(self, sim: Simulation) -> None:
        payload: dict[str, Any] = {
            "config": self.config_text,
            "outline": self.outline,
            "plan": self.plan,
            "recorders": {n: r.state_dict() for n, r in self.recorders.items() if has_state(r)},
            "sim": sim.get_state(),
            "spent": self.clock.totals() if self.clock is not None else None,
        }
        if self.protocol is not None:
            payload["protocol"] = self.protocol
        watch = {n: w.state_dict() for n, w in self.watchers.items() if has_state(w)}
        if watch:
            payload["watchers"] = watch
        save_checkpoint(self.path, payload)  # type: ignore[arg-type]
        self.last_step = sim.step
        self.last_wall = time.monotonic()

    def __call__(self, sim: Simulation) -> None:
        if self.last_step is None:
            self.last_step = sim.step
        if self.signum is not None:
            where = ""
            if self.path is not None:
                self.write(sim)
                where = f"; checkpoint {self.path} written, continue with --resume"
            raise RunInterrupted(
                f"run stopped by signal {self.signum} at step {sim.step}{where}", self.signum
            )
        if self.path is None:
            return
        due_steps = self.every_steps is not None and sim.step - self.last_step >= self.every_steps
        due_wall = (
            self.every_wall is not None and time.monotonic() - self.last_wall >= self.every_wall
        )
        if due_steps or due_wall:
            self.write(sim)

    @contextlib.contextmanager
    def signals(self) -> Iterator[None]:
        """Turn SIGTERM/SIGINT into a checkpoint at the next sample (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, _frame: object) -> None:
            self.signum = signum

        old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)


def load_matching_checkpoint(
    ckpt: Path, config_text: str, protocol: dict[str, Any], prims: np.ndarray
) -> dict[str, Any]:
    """The checkpoint ``ckpt`` if it belongs to this run (same configuration, protocol
    parameters and intruder), else :class:`CheckpointError`. A checkpoint without a
    ``protocol`` entry is a drag run's (written before the entry existed)."""
    payload = load_checkpoint(ckpt)
    saved_outline = payload.get("outline")
    same_outline = saved_outline is not None and np.array_equal(saved_outline, prims)
    same_protocol = payload.get("protocol", {"name": "drag"}) == protocol
    if payload["config"] != config_text or not same_outline or not same_protocol:
        raise CheckpointError(
            f"checkpoint {ckpt} belongs to a different configuration; use the same "
            "flags as the interrupted run, or delete the checkpoint"
        )
    return payload


def checkpoint_progress(result: str | os.PathLike[str], cfg: RunConfig | None = None) -> float:
    """The share (0-1) of the planned drag steps that the checkpoint beside ``result`` has
    done, for progress reports. :class:`CheckpointError` where it cannot be read, or, with
    ``cfg``, where it belongs to another configuration (a sweep then starts the run afresh)."""
    payload = load_checkpoint(checkpoint_path(result))
    if cfg is not None and payload.get("config") != cfg.model_dump_json():
        raise CheckpointError("checkpoint of another configuration")
    try:
        plan, step = payload["plan"], int(payload["sim"]["step"])
        done, planned = step - int(plan["start_step"]), int(plan["steps"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint without a drag plan ({exc!r})") from None
    return min(max(done / planned, 0.0), 1.0) if planned > 0 else 0.0
