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
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .bed import SETTLE_CHECKPOINT_WALL, free_surface_height, settled_bed
from .config import RunConfig, flatten_for_attrs
from .experiment import Progress, RunResult, free_measures, outline_from_config
from .io import FORMAT_VERSION, write_result
from .kernels.layout import A_N, X, Y
from .measure import IntruderRecorder
from .motion import lowest_point, motion_from_config
from .simulation import Simulation, auto_dt, check_dt

REST_TIME = 0.01  # s the body must stay below the stop speed
DEFAULT_DURATION = 1.0  # s
DEFAULT_SAMPLE = 1e-4  # s between samples


class _AtRest(Exception):
    """The dropped body came to rest (or ran out of time)."""


class _RestWatch:
    """Observer raising :class:`_AtRest` once the body rests for ``REST_TIME`` after contact."""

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


class ImpactExperiment:
    """Drop ``cfg.intruder`` onto the settled bed of ``cfg`` from ``height`` at ``speed``."""

    def __init__(
        self,
        cfg: RunConfig,
        *,
        height: float = 0.0,
        speed: float = 0.0,
        cache: str | os.PathLike | None = None,
        use_cache: bool = True,
        progress: Progress | None = None,
    ) -> None:
        if not (math.isfinite(height) and height >= 0.0):
            raise ValueError(f"impact height must be >= 0 m, got {height}")
        if not (math.isfinite(speed) and 0.0 <= speed <= 100.0):
            raise ValueError(f"impact speed must be in [0, 100] m/s, got {speed}")
        if cfg.drag.motion != "free":
            cfg = cfg.model_copy(update={"drag": cfg.drag.model_copy(update={"motion": "free"})})
        self.cfg = cfg
        self.height = float(height)
        self.speed = float(speed)
        self.v_impact = math.sqrt(speed * speed + 2.0 * cfg.container.gravity * height)
        if not self.v_impact > 0.0:
            raise ValueError("give a drop height > 0 m or an impact speed > 0 m/s")
        self.cache = cache
        self.use_cache = use_cache
        self.progress = progress
        self.outline = outline_from_config(cfg)
        self.dt_speed = cfg.numerics.dt_speed or max(2.0 * self.v_impact, 1.0)
        m_small = min(cfg.grains.masses)
        if cfg.numerics.dt == "auto":
            self.dt = auto_dt(m_small, cfg.contact.kappa, self.dt_speed, cfg.numerics.dt_fraction)
        else:
            self.dt = float(cfg.numerics.dt)
            check_dt(self.dt, m_small, cfg.contact.kappa, self.dt_speed)

    def _start(self, state) -> tuple[float, float]:
        """Reference point with the lowest point half a small grain above the grains below."""
        cfg = self.cfg
        x0 = cfg.drag.start_x if cfg.drag.start_x is not None else 0.5 * cfg.container.width
        reach = self.outline.bounding_radius
        under = np.abs(state.dyn[X] - x0) < reach + state.radius
        top = float(np.max(state.dyn[Y][under] + state.radius[under])) if under.any() else 0.0
        low = lowest_point(self.outline, 0.0, 0.0, 0.0)
        return x0, top + 0.5 * cfg.grains.d_small - low

    def run(self, out: str | os.PathLike | None = None) -> RunResult:
        """Settle (or load) the bed, drop the body, follow it to rest; write ``out`` if given."""
        cfg = self.cfg
        wall0 = time.perf_counter()
        bed = settled_bed(
            cfg, cache=self.cache, use_cache=self.use_cache, progress=self.progress,
            checkpoint_wall=SETTLE_CHECKPOINT_WALL,
        )  # fmt: skip
        state = bed.state.copy()
        surface = free_surface_height(state, cfg.container.width, cfg.bed.surface_column)
        x0, y0 = self._start(state)
        motion, launch = motion_from_config(cfg, self.outline)
        sim = Simulation(
            state, dt=self.dt, contact=cfg.contact, gravity=cfg.container.gravity,
            width=cfg.container.width, intruder=self.outline, intruder_position=(x0, y0),
            intruder_velocity=(launch[0], -self.v_impact), intruder_spin=cfg.drag.spin,
            motion=motion, numerics=cfg.numerics, profile_bins=cfg.measure.profile_bins,
            dt_speed=self.dt_speed,
        )  # fmt: skip
        every = max(int(round((cfg.measure.sample_interval or DEFAULT_SAMPLE) / self.dt)), 1)
        recorder = IntruderRecorder(self.outline.face_names, cfg.measure.profile_bins, 0.0, x0, y0)
        duration = cfg.drag.duration if cfg.drag.duration is not None else DEFAULT_DURATION
        sim.attach(recorder, every)
        sim.attach(
            _RestWatch(recorder, cfg.drag.stop_speed, self.outline.bounding_radius, duration), every
        )
        if self.progress is not None:
            progress = self.progress
            sim.attach(lambda s: progress(s.time, duration, "impact"), every * 50)
        wall_run = time.perf_counter()
        with contextlib.suppress(_AtRest):
            sim.run(int(math.ceil(duration / self.dt)) + every)
        wall_run = time.perf_counter() - wall_run
        sim.detach_all()
        ds = recorder.dataset()
        pts = self.outline.boundary_points(200)
        ds["intruder_outline_x"] = ("outline_point", pts[:, 0], {"units": "m"})
        ds["intruder_outline_y"] = ("outline_point", pts[:, 1], {"units": "m"})
        summary = self._summary(ds, sim, surface, (x0, y0), bed.from_cache)
        summary["wall_s"] = float(time.perf_counter() - wall0)
        summary["drag_wall_s"] = float(wall_run)
        ds.attrs.update(self._attrs(summary))
        if out is not None:
            path = write_result(ds, out)
            summary["output"] = str(path)
            return RunResult(dataset=ds, summary=summary, path=path)
        return RunResult(dataset=ds, summary=summary)

    def _summary(self, ds, sim: Simulation, surface: float, start, from_cache) -> dict[str, Any]:
        cfg = self.cfg
        out: dict[str, Any] = {"motion": "free", "shape": cfg.intruder.shape}
        out.update(free_measures(ds, self.outline, surface, cfg.drag.stop_speed))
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
            surface_height=float(surface),
            start_y=float(start[1]),
            at_rest=bool(sim.time < (cfg.drag.duration or DEFAULT_DURATION)),
            time=float(sim.time),
            grains=int(sim.state.n),
            steps=int(sim.step),
            dt=float(self.dt),
            seed=cfg.bed.seed,
            threads=int(sim.threads),
            bed_from_cache=bool(from_cache),
            output=None,
        )
        return out

    def _attrs(self, summary: dict[str, Any]) -> dict[str, Any]:
        attrs: dict[str, Any] = {
            "title": "graindrag impact run",
            "Conventions": "CF-1.10",
            "graindrag_version": __version__,
            "format_version": FORMAT_VERSION,
        }
        for key, value in summary.items():
            if value is None:
                continue
            attrs[key] = int(value) if isinstance(value, bool) else value
        attrs.update({f"config.{k}": v for k, v in flatten_for_attrs(self.cfg).items()})
        return attrs


def impact(
    cfg: RunConfig,
    *,
    height: float = 0.0,
    speed: float = 0.0,
    out: str | os.PathLike | None = None,
    cache: str | os.PathLike | None = None,
    progress: Progress | None = None,
) -> RunResult:
    """Drop ``cfg.intruder`` onto ``cfg``'s bed: ``impact(cfg, speed=1.0)`` (see module doc)."""
    exp = ImpactExperiment(cfg, height=height, speed=speed, cache=cache, progress=progress)
    return exp.run(Path(out) if out is not None else None)
