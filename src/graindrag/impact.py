"""Impact: a free intruder dropped onto a settled bed, followed until it comes to rest.

The body (``cfg.intruder``, mass and inertia from ``cfg.drag``, see :mod:`graindrag.motion`)
starts with its lowest point ``gap`` (half a small grain) above the highest grain under it,
centred at ``drag.start_x`` (default: mid-width), moving down at the speed it would have
after falling ``height`` from rest at ``speed``: ``v = sqrt(speed^2 + 2 g height)`` (the free
flight above the bed is exact ballistics, so it is skipped), plus ``drag.launch_velocity``'s
horizontal part. It is free in every dof unless ``drag.lock`` says otherwise. The run stops
when, after the first contact, the body has moved slower than ``drag.stop_speed`` (and
turned slower than ``stop_speed / bounding radius``) for ``REST_TIME``, or after
``drag.duration`` (default 1 s). Penetration is measured from the bed's free surface
(:func:`graindrag.bed.free_surface_height`) to the body's lowest point.

The drag path's parameters (``drag.travel``, ``drag.speed``, ``measure.snapshot_every``,
``measure.transient``) play no part and are not checked. Like a drag run, an impact run with
a result file checkpoints and resumes bit for bit (:meth:`Experiment.run`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .bed import free_surface_height
from .config import RunConfig
from .experiment.base import BedSource, Experiment, Observer, Progress
from .experiment.loop import StopRun
from .experiment.results import RunResult, free_measures
from .intruder import Outline
from .kernels.layout import A_N, X, Y
from .measure import IntruderRecorder, Recorder
from .motion import lowest_point, motion_from_config
from .simulation import Simulation
from .state import GrainState

REST_TIME = 0.01  # s the body must stay below the stop speed
DEFAULT_DURATION = 1.0  # s
DEFAULT_SAMPLE = 1e-4  # s between samples

#: the impact summary's keys, in its order
IMPACT_SUMMARY_KEYS = (
    "motion", "shape", "penetration", "impact_speed", "stop_time", "height", "speed",
    "launch_speed", "x_intruder", "y_intruder", "angle", "omega", "final_speed",
    "torque_mean", "intruder_mass", "intruder_inertia", "surface_height", "start_y",
    "at_rest", "time", "grains", "steps", "dt", "seed", "threads", "bed_from_cache",
    "output", "wall_s", "drag_wall_s",
)  # fmt: skip


class _AtRest(StopRun):
    """The dropped body came to rest (or ran out of time)."""


class _RestWatch:
    """Watcher raising :class:`_AtRest` once the body rests for ``REST_TIME`` after contact."""

    def __init__(
        self, recorder: IntruderRecorder, stop_speed: float, reach: float, t_end: float
    ) -> None:
        self.recorder = recorder
        self.stop_speed = stop_speed
        self.reach = reach
        self.t_end = t_end
        self.touched = False
        self.rest_since: float | None = None

    def __call__(self, sim: Simulation) -> None:
        vx, vy, omega = sim.intruder_velocity
        if not self.touched and self.recorder.totals:
            self.touched = bool(self.recorder.totals[-1][A_N] > 0)  # contacts in the interval
        moving = max(math.hypot(vx, vy), abs(omega) * self.reach)
        if self.touched and moving < self.stop_speed:
            if self.rest_since is None:
                self.rest_since = sim.time
            if sim.time - self.rest_since >= REST_TIME:
                raise _AtRest
        else:
            self.rest_since = None
        if sim.time >= self.t_end:
            raise _AtRest

    def state_dict(self) -> dict[str, Any]:
        return {"touched": self.touched, "rest_since": self.rest_since}

    def load_state(self, state: dict[str, Any]) -> None:
        self.touched = bool(state["touched"])
        rest = state["rest_since"]
        self.rest_since = None if rest is None else float(rest)


class ImpactExperiment(Experiment):
    """Drop ``cfg.intruder`` onto the settled bed of ``cfg`` from ``height`` at ``speed``.

    ``observers``, ``bed`` and ``outline``: as for :class:`~graindrag.DragExperiment`.
    """

    name = "impact"
    title = "graindrag impact run"
    output_attr = False
    summary_keys = IMPACT_SUMMARY_KEYS
    summary_booleans = ("bed_from_cache", "at_rest")

    def __init__(
        self,
        cfg: RunConfig,
        *,
        height: float = 0.0,
        speed: float = 0.0,
        cache: str | os.PathLike | None = None,
        use_cache: bool = True,
        progress: Progress | None = None,
        observers: Sequence[Recorder] = (),
        bed: BedSource | None = None,
        outline: Outline | None = None,
    ) -> None:
        if not (math.isfinite(height) and height >= 0.0):
            raise ValueError(f"impact height must be >= 0 m, got {height}")
        if not (math.isfinite(speed) and 0.0 <= speed <= 100.0):
            raise ValueError(f"impact speed must be in [0, 100] m/s, got {speed}")
        if cfg.body:
            raise ValueError(
                "[[body]]: an impact drops one body; further bodies run in drag runs only"
            )
        if cfg.drag.motion != "free":
            cfg = cfg.model_copy(update={"drag": cfg.drag.model_copy(update={"motion": "free"})})
        self.height = float(height)
        self.speed = float(speed)
        self.v_impact = math.sqrt(speed * speed + 2.0 * cfg.container.gravity * height)
        if not self.v_impact > 0.0:
            raise ValueError("give a drop height > 0 m or an impact speed > 0 m/s")
        super().__init__(
            cfg, cache=cache, use_cache=use_cache, progress=progress, observers=observers,
            bed=bed, outline=outline,
        )  # fmt: skip

    def step_speed(self) -> float:
        return self.cfg.numerics.dt_speed or max(2.0 * self.v_impact, 1.0)

    def protocol_params(self) -> dict[str, Any]:
        return {"name": self.name, "height": self.height, "speed": self.speed}

    def duration(self) -> float:
        """The longest the body is followed: ``drag.duration``, default 1 s."""
        return self.cfg.drag.duration if self.cfg.drag.duration is not None else DEFAULT_DURATION

    def _start(self, state: GrainState) -> tuple[float, float]:
        """Reference point with the lowest point half a small grain above the grains below."""
        cfg = self.cfg
        x0 = cfg.drag.start_x if cfg.drag.start_x is not None else 0.5 * cfg.container.width
        reach = self.outline.bounding_radius
        under = np.abs(state.dyn[X] - x0) < reach + state.radius
        top = float(np.max(state.dyn[Y][under] + state.radius[under])) if under.any() else 0.0
        low = lowest_point(self.outline, 0.0, 0.0, 0.0)
        return x0, top + 0.5 * cfg.grains.d_small - low

    def start(self, settle_wall: float | None) -> tuple[Simulation, dict[str, Any]]:
        """Settle (or load) the bed and place the body above it, falling."""
        cfg = self.cfg
        bed = self.settled(settle_wall)
        state = bed.state.copy()
        surface = free_surface_height(state, cfg.container.width, cfg.bed.surface_column)
        x0, y0 = self._start(state)
        motion, launch = motion_from_config(cfg, self.outline)
        sim = self._simulation(
            state, (x0, y0), intruder_velocity=(launch[0], -self.v_impact),
            intruder_spin=cfg.drag.spin, motion=motion,
        )  # fmt: skip
        every = max(int(round((cfg.measure.sample_interval or DEFAULT_SAMPLE) / self.dt)), 1)
        plan = {
            "start_step": sim.step,
            "steps": int(math.ceil(self.duration() / self.dt)) + every,
            "every": every,
            "x_start": x0,
            "y_start": y0,
            "surface": surface,
            "bed_from_cache": bed.from_cache,
        }
        return sim, plan

    def builtin_recorders(self, plan: dict[str, Any]) -> dict[str, Recorder]:
        cfg = self.cfg
        forces = IntruderRecorder(
            self.outline.face_names, cfg.measure.profile_bins, 0.0, plan["x_start"],
            plan["y_start"],
        )  # fmt: skip
        return {"forces": forces}

    def watchers(self, plan: dict[str, Any], recorders: dict[str, Recorder]) -> dict[str, Any]:
        forces = recorders["forces"]
        assert isinstance(forces, IntruderRecorder)
        reach = self.outline.bounding_radius
        return {"rest": _RestWatch(forces, self.cfg.drag.stop_speed, reach, self.duration())}

    def report(self, plan: dict[str, Any]) -> tuple[Observer, int] | None:
        if self.progress is None:
            return None
        progress, duration = self.progress, self.duration()
        return (lambda s: progress(s.time, duration, "impact")), plan["every"] * 50

    def summarise(
        self, ds: xr.Dataset, sim: Simulation, plan: dict[str, Any], spent: dict[str, float]
    ) -> dict[str, Any]:
        cfg = self.cfg
        out: dict[str, Any] = {"motion": "free", "shape": cfg.intruder.shape}
        out.update(free_measures(ds, self.outline, plan["surface"], cfg.drag.stop_speed))
        vx, vy, omega = sim.intruder_velocity
        x, y = sim.intruder_position
        mask = ds["contacts"].values > 0
        torque = ds["torque"].values[mask]
        out.update(
            height=self.height,
            speed=self.speed,
            launch_speed=self.v_impact,
            x_intruder=x,
            y_intruder=y,
            angle=sim.intruder_angle,
            omega=omega,
            final_speed=math.hypot(vx, vy),
            torque_mean=float(torque.mean()) if torque.size else math.nan,
            intruder_mass=float(sim.motion.mass),
            intruder_inertia=float(sim.motion.inertia),
            surface_height=float(plan["surface"]),
            start_y=float(plan["y_start"]),
            at_rest=bool(sim.time < self.duration()),
            time=float(sim.time),
            grains=int(sim.state.n),
            steps=int(sim.step),
            dt=float(self.dt),
            seed=cfg.bed.seed,
            threads=int(sim.threads),
            bed_from_cache=bool(plan["bed_from_cache"]),
            output=None,
            wall_s=float(spent["wall"]),
            drag_wall_s=float(spent["wall_drag"]),
        )
        return out


def impact(
    cfg: RunConfig,
    *,
    height: float = 0.0,
    speed: float = 0.0,
    out: str | os.PathLike | None = None,
    cache: str | os.PathLike | None = None,
    progress: Progress | None = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
    checkpoint_wall: float | None = 600.0,
) -> RunResult:
    """Drop ``cfg.intruder`` onto ``cfg``'s bed: ``impact(cfg, speed=1.0)`` (see module doc).

    ``resume``, ``checkpoint_every`` and ``checkpoint_wall``: as for ``graindrag.run`` (see
    :meth:`graindrag.experiment.base.Experiment.run`): with ``out``, checkpoints go to
    ``out.ckpt``, and ``resume=True`` continues from one bit for bit, or returns the finished
    result if ``out`` is complete.
    """
    exp = ImpactExperiment(cfg, height=height, speed=speed, cache=cache, progress=progress)
    return exp.run(
        Path(out) if out is not None else None,
        resume=resume,
        checkpoint_every=checkpoint_every,
        checkpoint_wall=checkpoint_wall,
    )
