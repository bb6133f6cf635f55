"""One drag run, end to end: bed -> intruder placement -> drag -> measurements -> result file.

The intruder starts at ``x = drag.start_x`` (default 1.5 d_I from the wall it leaves) and
``y = surface - depth`` (see :mod:`graindrag.bed` for the surface and the insertion
procedure), then moves at the constant speed ``drag.speed`` in the direction
``drag.direction`` (default +x), without rotating, for ``drag.travel`` (default
270 d_small). Drag is the force component opposite to the velocity, lift the component along
the velocity turned by +90 deg (for the default +x motion: the vertical force, up > 0); see
:func:`motion_axes`. Time averages exclude the first ``measure.transient`` of travel and carry a
standard error from block averaging (``measure.block_count`` blocks).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from . import __version__
from .analysis.blocking import block_mean_sem
from .bed import (
    SETTLE_CHECKPOINT_WALL,
    BedError,
    SettledBed,
    carve,
    check_depth,
    depth_limits,
    free_surface_height,
    settled_bed,
    surface_upper_bound,
)
from .checkpoint import CheckpointError, checkpoint_path, load_checkpoint, save_checkpoint
from .config import RunConfig, flatten_for_attrs
from .intruder import Outline, make_outline
from .io import FORMAT_VERSION, is_complete, read_result, write_result
from .measure import FlowField, IntruderRecorder, SnapshotRecorder
from .physics import froude, hertz_contact_time
from .simulation import Simulation, auto_dt, check_dt
from .state import GrainState

Progress = Callable[[float, float, str], None]


def outline_from_config(cfg: RunConfig) -> Outline:
    """The intruder outline that ``cfg.intruder`` describes."""
    it = cfg.intruder
    if it.shape in ("circle", "half_circle", "inverted_half_circle"):
        return make_outline(it.shape, diameter=it.diameter)
    if it.shape == "ellipse":
        a = it.semi_major if it.semi_major is not None else 0.5 * it.diameter
        b = it.semi_minor if it.semi_minor is not None else 0.25 * it.diameter
        return make_outline(
            "ellipse", semi_major=a, semi_minor=b, angle_of_attack=it.angle_of_attack
        )
    if it.shape == "plate":
        return make_outline(
            "plate",
            length=it.plate_length,
            thickness=it.plate_thickness,
            angle_of_attack=it.angle_of_attack,
        )
    return make_outline("polygon", vertices=np.asarray(it.vertices, dtype=float))


def motion_axes(cfg: RunConfig) -> tuple[float, float, float, float]:
    """``(ex, ey, lx, ly)``: the unit velocity (cos g, sin g) and the lift axis (-sin g, cos g).

    The one place that turns ``drag.direction`` g into vectors: the intruder moves with
    ``speed * e``; drag = -F . e, lift = F . l. For g = 0, e = (1, 0) and l = (0, 1) exactly.
    """
    g = cfg.drag.direction
    c, s = math.cos(g), math.sin(g)
    return c, s, -s, c


def check_path_depth(cfg: RunConfig, outline: Outline, surface: float) -> None:
    """Refuse a path whose END leaves the bed: the depth there must be in the start's range."""
    if cfg.drag.direction == 0.0:
        return
    lo, hi = depth_limits(cfg, outline, surface)
    end = cfg.drag.depth - cfg.resolved_travel() * math.sin(cfg.drag.direction)
    if not lo < end <= hi:
        raise BedError(
            f"drag.travel={cfg.resolved_travel():g} m in drag.direction="
            f"{cfg.drag.direction:g} rad from drag.depth={cfg.drag.depth:g} m ends at depth "
            f"{end:.4g} m, outside ({lo:g}, {hi:.4g}] m: the intruder would leave the bed "
            "(shorten drag.travel, or change the depth)"
        )


def project_forces(ds: xr.Dataset, cfg: RunConfig) -> xr.Dataset:
    """Turn the recorder's (-F_x, F_y) variables into (drag, lift) along the motion axes.

    The recorder stores drag = -F_x and lift = F_y, which are the drag and lift of the
    default +x motion; any other direction gets them rotated here (and its displacement
    measured along the path). Direction 0 returns ``ds`` untouched (bitwise).
    """
    if cfg.drag.direction == 0.0:
        return ds
    ex, ey, lx, ly = motion_axes(cfg)
    pairs = [("drag", "lift"), ("drag_top", "lift_top"), ("drag_bottom", "lift_bottom")]
    pairs += [("face_drag", "face_lift"), ("profile_drag", "profile_lift")]
    for d_name, l_name in pairs:
        fx, fy = -ds[d_name].values, ds[l_name].values
        ds[d_name].values = -(fx * ex + fy * ey)
        ds[l_name].values = fx * lx + fy * ly
    ds["drag"].attrs["long_name"] = "drag (force opposite to V)"
    ds["lift"].attrs["long_name"] = "lift (force along V turned by +90 deg)"
    # the prescribed velocity is constant, so the path length is speed * time
    ds["displacement"].values = cfg.drag.speed * ds["time"].values
    return ds


def drag_dt(cfg: RunConfig) -> float:
    """Drag-phase step: explicit, or t_c/dt_fraction at dt_speed (default max(2 V, 1 m/s))."""
    speed = cfg.numerics.dt_speed or max(2.0 * cfg.drag.speed, 1.0)
    m_small = min(cfg.grains.masses)
    if cfg.numerics.dt == "auto":
        return auto_dt(m_small, cfg.contact.kappa, speed, cfg.numerics.dt_fraction)
    dt = float(cfg.numerics.dt)
    check_dt(dt, m_small, cfg.contact.kappa, speed)
    return dt


SUMMARY_SERIES = (
    "drag",
    "lift",
    "lift_top",
    "lift_bottom",
    "drag_top",
    "drag_bottom",
    "contacts",
    "contacts_top",
    "contacts_bottom",
)


def mean_sem(values: np.ndarray, blocks: int) -> tuple[float, float]:
    """Block-average mean and standard error; NaN error when too few samples for 2 blocks."""
    if values.size >= blocks:
        return block_mean_sem(values, blocks)
    if values.size >= 4:
        return block_mean_sem(values, 2)
    mean = float(np.mean(values)) if values.size else math.nan
    return mean, math.nan


@dataclass
class RunResult:
    """What a run produced: the dataset, its one-line summary and where it was written."""

    dataset: xr.Dataset
    summary: dict[str, Any]
    path: Path | None = None


class DragExperiment:
    """A drag run described by a :class:`RunConfig`; ``run()`` executes it."""

    def __init__(
        self,
        cfg: RunConfig,
        *,
        cache: str | os.PathLike | None = None,
        use_cache: bool = True,
        progress: Progress | None = None,
    ) -> None:
        self.cfg = cfg
        self.cache = cache
        self.use_cache = use_cache
        self.progress = progress
        self.outline = outline_from_config(cfg)
        self.dt = drag_dt(cfg)
        check_depth(cfg, self.outline, surface_upper_bound(cfg), bound=True)  # before settling
        check_path_depth(cfg, self.outline, surface_upper_bound(cfg))

    # ------------------------------------------------------------------ phases
    def prepare(
        self, settle_checkpoint_wall: float | None = SETTLE_CHECKPOINT_WALL
    ) -> tuple[Simulation, SettledBed, float]:
        """Settled bed with the intruder in place and relaxed; returns (sim, bed, surface).

        Settling a new bed checkpoints into the bed cache every ``settle_checkpoint_wall``
        seconds (see :func:`graindrag.bed.settled_bed`).
        """
        cfg = self.cfg
        x0 = cfg.resolved_start_x()
        base = settled_bed(
            cfg,
            cache=self.cache,
            use_cache=self.use_cache,
            progress=self.progress,
            checkpoint_wall=settle_checkpoint_wall,
        )
        if cfg.bed.insertion == "carve":
            iy = check_depth(cfg, self.outline, base.surface_height)
            check_path_depth(cfg, self.outline, base.surface_height)
            state = carve(base.state, self.outline, x0, iy)
            bed = base
        else:
            lift = self.outline.area / cfg.container.width
            iy = check_depth(cfg, self.outline, base.surface_height + lift)
            bed = settled_bed(
                cfg,
                cache=self.cache,
                use_cache=self.use_cache,
                progress=self.progress,
                intruder=(self.outline, x0, iy),
                checkpoint_wall=settle_checkpoint_wall,
            )
            state = bed.state.copy()
        sim = self._simulation(state, (x0, iy))
        if cfg.bed.insertion == "carve" and cfg.bed.relax_time > 0:
            sim.run(int(math.ceil(cfg.bed.relax_time / self.dt)))
        surface = free_surface_height(sim.state, cfg.container.width, cfg.bed.surface_column)
        return sim, bed, surface

    def plan(self, sim: Simulation, bed: SettledBed, surface: float) -> dict[str, Any]:
        """Step counts and schedules of the drag phase, fixed when it starts."""
        cfg = self.cfg
        steps = int(math.ceil(cfg.resolved_travel() / (cfg.drag.speed * self.dt)))
        every = max(int(round(cfg.resolved_sample_interval() / self.dt)), 1)
        samples = steps // every
        n_snap = cfg.measure.snapshots
        start = sim.step
        x_start, iy = sim.intruder_position
        return {
            "start_step": start,
            "t0": sim.time,
            "steps": steps,
            "every": every,
            "x_start": x_start,
            "iy": iy,
            "surface": surface,
            "bed_from_cache": bed.from_cache,
            "snap_steps": sorted(
                {start + every * max(1, round(samples * (k + 1) / n_snap)) for k in range(n_snap)}
            ),
        }

    def recorders(self, plan: dict[str, Any]) -> dict[str, Any]:
        """The run's observers (forces and profiles, flow fields, snapshots) for ``plan``."""
        cfg = self.cfg
        t0 = plan["t0"]
        transient_time = cfg.resolved_transient() / cfg.drag.speed
        return {
            "forces": IntruderRecorder(
                self.outline.face_names, cfg.measure.profile_bins, t0, plan["x_start"]
            ),
            "flow": FlowField(
                cfg.measure.field_window, cfg.measure.field_cell, t0 + transient_time
            ),
            "snaps": SnapshotRecorder(plan["snap_steps"], t0),
        }

    def _simulation(self, state: GrainState, position: tuple[float, float]) -> Simulation:
        """The drag-phase Simulation of this run's config for ``state``."""
        cfg = self.cfg
        return Simulation(
            state, dt=self.dt, contact=cfg.contact, gravity=cfg.container.gravity,
            width=cfg.container.width, intruder=self.outline, intruder_position=position,
            numerics=cfg.numerics, profile_bins=cfg.measure.profile_bins,
        )  # fmt: skip

    def _restore(self, saved: dict[str, Any]) -> Simulation:
        """A Simulation continuing bit for bit from a checkpoint's saved state."""
        state = GrainState(saved["dyn"], saved["prop"], saved["ids"])
        sim = self._simulation(state, (0.0, 0.0))
        sim.set_state(saved)
        return sim

    def run(
        self,
        out: str | os.PathLike | None = None,
        *,
        resume: bool = False,
        checkpoint_every: int | None = None,
        checkpoint_wall: float | None = 600.0,
    ) -> RunResult:
        """Prepare, drag, measure; write the result file if ``out`` is given.

        With ``out``, a checkpoint ``out.ckpt`` is written every ``checkpoint_every`` steps
        and/or ``checkpoint_wall`` seconds of wall time (at the next sample), and when
        SIGTERM or SIGINT arrives (then :class:`RunInterrupted` is raised). ``resume``
        continues from that checkpoint, bitwise identical to an uninterrupted run, or returns
        the finished result if ``out`` is already complete. Settling a new bed checkpoints
        into the bed cache every ``min(checkpoint_wall, 60 s)`` whether or not ``out`` is
        given (see :func:`graindrag.bed.settled_bed`).
        """
        cfg = self.cfg
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        out = Path(out) if out is not None else None
        ckpt = checkpoint_path(out) if out is not None else None
        if resume and out is not None and is_complete(out):
            ds = read_result(out)
            return RunResult(dataset=ds, summary=summary_from_attrs(ds), path=out)
        config_text = cfg.model_dump_json()
        if resume and ckpt is not None and ckpt.exists():
            payload = load_checkpoint(ckpt)
            if payload["config"] != config_text:
                raise CheckpointError(
                    f"checkpoint {ckpt} belongs to a different configuration; use the same "
                    "flags as the interrupted run, or delete the checkpoint"
                )
            plan, recorders = payload["plan"], payload["recorders"]
            sim = self._restore(payload["sim"])
        else:
            settle_wall = SETTLE_CHECKPOINT_WALL
            if checkpoint_wall is not None:
                settle_wall = min(checkpoint_wall, SETTLE_CHECKPOINT_WALL)
            sim, bed, surface = self.prepare(settle_wall)
            sim.take_intruder_sums()  # discard what the relaxation accumulated
            ex, ey, _, _ = motion_axes(cfg)
            sim.set_intruder_velocity(cfg.drag.speed * ex, cfg.drag.speed * ey)
            plan = self.plan(sim, bed, surface)
            recorders = self.recorders(plan)
        every, origin, steps = plan["every"], plan["start_step"], plan["steps"]
        for recorder in recorders.values():
            sim.attach(recorder, every, origin)
        if self.progress is not None:
            progress = self.progress
            report = every * max(steps // (200 * every), 1)
            sim.attach(lambda s: progress(s.step - origin, steps, "dragging"), report, origin)
        guard = _Checkpointer(ckpt, plan, recorders, config_text, checkpoint_every, checkpoint_wall)
        sim.attach(guard, every, origin)
        wall_drag = time.perf_counter()
        with guard.signals():
            sim.run(origin + steps - sim.step)
        wall_drag = time.perf_counter() - wall_drag
        sim.detach_all()
        ds = self._dataset(recorders)
        wall = time.perf_counter() - wall0
        summary = self._summary(ds, sim, plan, wall, wall_drag, time.process_time() - cpu0)
        ds.attrs.update(self._attrs(summary))
        path = None
        if out is not None:
            path = write_result(ds, out)
            summary["output"] = str(path)
            ds.attrs["output"] = str(path)
            if ckpt is not None and ckpt.exists():
                ckpt.unlink()
        return RunResult(dataset=ds, summary=summary, path=path)

    def _dataset(self, recorders: dict[str, Any]) -> xr.Dataset:
        """The result dataset from the recorders (see the result schema in the README)."""
        forces, flow, snaps = recorders["forces"], recorders["flow"], recorders["snaps"]
        ds = xr.merge([forces.dataset(), flow.dataset(), snaps.dataset()], combine_attrs="override")
        ds = project_forces(ds, self.cfg)
        ds.attrs = {"field_samples": flow.samples}
        in_avg = (ds["displacement"].values >= self.cfg.resolved_transient()).astype(np.int8)
        ds["in_average"] = ("time", in_avg, {"units": "1", "long_name": "used in averages"})
        pts = self.outline.boundary_points(200)
        ds["intruder_outline_x"] = ("outline_point", pts[:, 0], {"units": "m"})
        ds["intruder_outline_y"] = ("outline_point", pts[:, 1], {"units": "m"})
        return ds

    # ------------------------------------------------------------------ reporting
    def _summary(self, ds, sim, plan, wall, wall_drag, cpu) -> dict[str, Any]:
        cfg = self.cfg
        mask = ds["in_average"].values == 1
        out: dict[str, Any] = {}
        for name in SUMMARY_SERIES:
            mean, sem = mean_sem(ds[name].values[mask], cfg.measure.block_count)
            out[f"{name}_mean"] = float(mean)
            out[f"{name}_sem"] = float(sem)
        m_small = min(cfg.grains.masses)
        surface, iy, steps = plan["surface"], plan["iy"], plan["steps"]
        out.update(
            shape=cfg.intruder.shape,
            speed=cfg.drag.speed,
            depth=cfg.drag.depth,
            direction=cfg.drag.direction,
            depth_measured=float(surface - iy),
            surface_height=float(surface),
            intruder_y=float(iy),
            froude=froude(cfg.drag.speed, cfg.container.gravity, cfg.intruder.diameter),
            seed=cfg.bed.seed,
            grains=int(sim.state.n),
            steps=int(steps),
            dt=float(self.dt),
            t_c=hertz_contact_time(0.5 * m_small, cfg.contact.kappa, max(2 * cfg.drag.speed, 1)),
            samples=int(ds.sizes["time"]),
            samples_averaged=int(mask.sum()),
            threads=int(sim.threads),
            bed_from_cache=bool(plan["bed_from_cache"]),
            wall_s=float(wall),
            cpu_s=float(cpu),
            drag_wall_s=float(wall_drag),
            particle_steps_per_s=float(sim.state.n * steps / max(wall_drag, 1e-9)),
            output=None,
        )
        return out

    def _attrs(self, summary: dict[str, Any]) -> dict[str, Any]:
        attrs: dict[str, Any] = {
            "title": "graindrag drag run",
            "Conventions": "CF-1.10",
            "graindrag_version": __version__,
            "format_version": FORMAT_VERSION,
            "source": "graindrag 2D soft-sphere DEM (Potiguar & Ding, PRE 88, 012204 (2013))",
        }
        for key, value in summary.items():
            if value is None:
                continue
            attrs[key] = int(value) if isinstance(value, bool) else value
        attrs.update({f"config.{k}": v for k, v in flatten_for_attrs(self.cfg).items()})
        return attrs


class RunInterrupted(RuntimeError):
    """SIGTERM/SIGINT stopped a run; the message says where its checkpoint is."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum


class _Checkpointer:
    """Observer writing checkpoints on a step or wall-time cadence and on SIGTERM/SIGINT."""

    def __init__(self, path, plan, recorders, config_text, every_steps, every_wall) -> None:
        self.path = path
        self.plan = plan
        self.recorders = recorders
        self.config_text = config_text
        self.every_steps = every_steps
        self.every_wall = every_wall
        self.last_step: int | None = None
        self.last_wall = time.monotonic()
        self.signum: int | None = None

    def write(self, sim: Simulation) -> None:
        save_checkpoint(
            self.path,
            {
                "config": self.config_text,
                "plan": self.plan,
                "recorders": self.recorders,
                "sim": sim.get_state(),
            },
        )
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
    def signals(self):
        """Turn SIGTERM/SIGINT into a checkpoint at the next sample (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum, _frame):
            self.signum = signum

        old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)


def summary_from_attrs(ds: xr.Dataset) -> dict[str, Any]:
    """The run summary stored in a result file's attributes."""
    keys = [f"{n}_{k}" for n in SUMMARY_SERIES for k in ("mean", "sem")] + [
        "shape",
        "speed",
        "depth",
        "direction",
        "depth_measured",
        "surface_height",
        "intruder_y",
        "froude",
        "seed",
        "grains",
        "steps",
        "dt",
        "t_c",
        "samples",
        "samples_averaged",
        "threads",
        "bed_from_cache",
        "wall_s",
        "cpu_s",
        "drag_wall_s",
        "particle_steps_per_s",
        "output",
    ]
    return {k: _plain(ds.attrs[k]) for k in keys if k in ds.attrs}


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def config_from_overrides(base: RunConfig | None = None, **overrides: Any) -> RunConfig:
    """A RunConfig from flat names (``speed``, ``depth``, ``shape``, ``grains``, ``width``,
    ``travel``, ``seed``, ``threads``, ...) or dotted ``section.name`` keys."""
    data = base.model_dump() if base is not None else {}
    aliases = {
        "speed": "drag.speed",
        "depth": "drag.depth",
        "travel": "drag.travel",
        "start_x": "drag.start_x",
        "shape": "intruder.shape",
        "diameter": "intruder.diameter",
        "grains": "bed.grains",
        "seed": "bed.seed",
        "width": "container.width",
        "threads": "numerics.threads",
        "dt": "numerics.dt",
    }
    for key, value in overrides.items():
        if value is None:
            continue
        dotted = aliases.get(key, key)
        if "." not in dotted:
            raise ValueError(
                f"unknown run parameter {key!r}; use one of {sorted(aliases)} or section.name"
            )
        section, name = dotted.split(".", 1)
        data.setdefault(section, {})[name] = value
    return RunConfig.model_validate(data)


def run(
    cfg: RunConfig | None = None,
    *,
    out: str | os.PathLike | None = None,
    cache: str | os.PathLike | None = None,
    progress: Progress | None = None,
    resume: bool = False,
    **overrides: Any,
) -> RunResult:
    """Run one drag experiment: ``graindrag.run(speed="103 cm/s", depth="3.75 cm", ...)``."""
    cfg = config_from_overrides(cfg, **overrides) if overrides or cfg is None else cfg
    return DragExperiment(cfg, cache=cache, progress=progress).run(out, resume=resume)
