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
from collections.abc import Callable, Sequence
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
    load_bed,
    settled_bed,
    surface_upper_bound,
)
from .checkpoint import CheckpointError, checkpoint_path, load_checkpoint, save_checkpoint
from .config import RunConfig, flatten_for_attrs
from .configure import config_from_overrides
from .intruder import Outline
from .io import FORMAT_VERSION, is_complete, read_result, write_result
from .measure import FlowField, IntruderRecorder, Recorder, SnapshotRecorder
from .measure.protocol import check_recorder
from .motion import lowest_point, motion_axes, motion_from_config, run_steps
from .physics import froude, hertz_contact_time
from .shapes import outline_from_config as outline_from_config  # re-export
from .simulation import Simulation, auto_dt, check_dt
from .state import GrainState

Progress = Callable[[float, float, str], None]
BedSource = SettledBed | str | os.PathLike[str]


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


def dt_speed(cfg: RunConfig) -> float:
    """Relative speed at which the drag step's t_c is taken: ``numerics.dt_speed`` or
    max(2 V, 1 m/s). The step rule and the Simulation's step guard both use it."""
    return cfg.numerics.dt_speed or max(2.0 * cfg.drag.speed, 1.0)


def drag_dt(cfg: RunConfig) -> float:
    """Drag-phase step: explicit, or t_c/dt_fraction at :func:`dt_speed`."""
    speed = dt_speed(cfg)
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
    "torque",
    "speed",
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
    """A drag run described by a :class:`RunConfig`; ``run()`` executes it.

    ``observers``: your own recorders (see :mod:`graindrag.measure.protocol`), called every
    sample after the built-in ones; their variables go into the result. ``bed``: a
    :class:`~graindrag.bed.SettledBed` (e.g. from :func:`~graindrag.bed.bed_from_arrays`) or
    the path of one written by :func:`~graindrag.bed.save_bed`, used instead of generating
    and settling ``cfg.bed`` (``bed.insertion`` must then be ``carve``). ``outline``: an
    :class:`~graindrag.intruder.Outline` used instead of ``cfg.intruder``'s shape
    (``intruder.diameter`` stays the reference length: default start_x, transient, Froude).
    """

    def __init__(
        self,
        cfg: RunConfig,
        *,
        cache: str | os.PathLike[str] | None = None,
        use_cache: bool = True,
        progress: Progress | None = None,
        observers: Sequence[Recorder] = (),
        bed: BedSource | None = None,
        outline: Outline | None = None,
    ) -> None:
        self.cfg = cfg
        self.cache = cache
        self.use_cache = use_cache
        self.progress = progress
        for k, obs in enumerate(observers):
            check_recorder(obs, f"observers[{k}]")
        self.observers = list(observers)
        if outline is not None and not isinstance(outline, Outline):
            raise TypeError(f"outline must be a graindrag.Outline, got {type(outline).__name__}")
        self.custom_outline = outline is not None
        self.outline = outline if outline is not None else outline_from_config(cfg)
        self.bed_source: str | None = None
        self.bed: SettledBed | None = None
        if bed is not None:
            if cfg.bed.insertion != "carve":
                raise BedError(
                    "a given bed needs bed.insertion='carve' (settle_with settles a new bed "
                    f"around the intruder), got {cfg.bed.insertion!r}"
                )
            if isinstance(bed, SettledBed):
                self.bed, self.bed_source = bed, bed.key
            else:
                self.bed, self.bed_source = load_bed(bed), str(bed)
        self.dt = drag_dt(cfg)
        if self.bed is not None:
            check_depth(cfg, self.outline, self.bed.surface_height)
            check_path_depth(cfg, self.outline, self.bed.surface_height)
        else:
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
        if self.bed is not None:
            base = self.bed
        else:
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
        steps = run_steps(cfg, self.dt)
        every = max(int(round(cfg.resolved_sample_interval() / self.dt)), 1)
        samples = steps // every
        start = sim.step
        x_start, iy = sim.intruder_position
        return {
            "far_field_start": sim.far_field_counters(),
            "list_rebuilds_start": sim.rebuilds,
            "start_step": start,
            "t0": sim.time,
            "steps": steps,
            "every": every,
            "x_start": x_start,
            "iy": iy,
            "surface": surface,
            "bed_from_cache": bed.from_cache,
            "snap_steps": [start + every * k for k in self._snapshot_samples(samples, every)],
        }

    def _snapshot_samples(self, samples: int, every: int) -> list[int]:
        """Indices (1..samples) of the samples that store a configuration: one at each
        ``measure.snapshot_every`` of travel (the nearest sample), else ``measure.snapshots``
        evenly spaced ending at the last sample."""
        cfg = self.cfg
        spacing = cfg.measure.snapshot_every
        if spacing is None:
            n_snap = cfg.measure.snapshots
            return sorted({max(1, round(samples * (k + 1) / n_snap)) for k in range(n_snap)})
        sample_travel = every * self.dt * cfg.drag.speed
        count = int(math.floor(cfg.resolved_travel() / spacing * (1 + 1e-9)))
        wanted = (round(j * spacing / sample_travel) for j in range(1, count + 1))
        return sorted({min(samples, max(1, k)) for k in wanted})

    def recorders(self, plan: dict[str, Any]) -> dict[str, Recorder]:
        """The run's recorders for ``plan``: the built-in ones (forces and profiles, flow
        fields, snapshots), then the user's observers (``observer0``, ``observer1`` ...)."""
        cfg = self.cfg
        t0 = plan["t0"]
        transient_time = cfg.resolved_transient() / cfg.drag.speed
        built: dict[str, Recorder] = {
            "forces": IntruderRecorder(
                self.outline.face_names, cfg.measure.profile_bins, t0, plan["x_start"], plan["iy"]
            ),
            "flow": FlowField(
                cfg.measure.field_window, cfg.measure.field_cell, t0 + transient_time
            ),
            "snaps": SnapshotRecorder(plan["snap_steps"], t0),
        }
        built.update({f"observer{k}": obs for k, obs in enumerate(self.observers)})
        return built

    def _restored_recorders(self, plan: dict[str, Any], saved: dict[str, Any]) -> dict[str, Any]:
        """This run's recorders, each with the state a checkpoint saved for it."""
        recorders = self.recorders(plan)
        for name, rec in recorders.items():
            has_state = callable(getattr(rec, "state_dict", None))
            if not has_state:
                continue  # stateless: used as given
            if name not in saved:
                raise CheckpointError(
                    f"the checkpoint holds no state for recorder {name!r} "
                    f"({type(rec).__name__}); resume with the observers of the interrupted run"
                )
            recorders[name] = type(rec).from_state(saved[name])  # type: ignore[attr-defined]
        return recorders

    def _simulation(self, state: GrainState, position: tuple[float, float]) -> Simulation:
        """The drag-phase Simulation of this run's config for ``state``."""
        cfg = self.cfg
        return Simulation(
            state, dt=self.dt, contact=cfg.contact, gravity=cfg.container.gravity,
            width=cfg.container.width, intruder=self.outline, intruder_position=position,
            numerics=cfg.numerics, profile_bins=cfg.measure.profile_bins,
            dt_speed=dt_speed(cfg),
        )  # fmt: skip

    def _restore(self, saved: dict[str, Any]) -> Simulation:
        """A Simulation continuing bit for bit from a checkpoint's saved state."""
        state = GrainState(saved["dyn"], saved["prop"], saved["ids"])
        sim = self._simulation(state, (0.0, 0.0))
        sim.motion = motion_from_config(self.cfg, self.outline)[0]
        sim.set_state(saved)  # the saved mpar and ist hold the motion state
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
        clock = _RunClock()
        out = Path(out) if out is not None else None
        ckpt = checkpoint_path(out) if out is not None else None
        if resume and out is not None and is_complete(out):
            ds = read_result(out)
            return RunResult(dataset=ds, summary=summary_from_attrs(ds), path=out)
        config_text = cfg.model_dump_json()
        if resume and ckpt is not None and ckpt.exists():
            payload = load_checkpoint(ckpt)
            saved_outline = payload.get("outline")
            same_outline = saved_outline is not None and np.array_equal(
                saved_outline, self.outline.prims
            )
            if payload["config"] != config_text or not same_outline:
                raise CheckpointError(
                    f"checkpoint {ckpt} belongs to a different configuration; use the same "
                    "flags as the interrupted run, or delete the checkpoint"
                )
            plan = payload["plan"]
            clock.carry(payload.get("spent"))  # absent from checkpoints of older versions
            recorders = self._restored_recorders(plan, payload["recorders"])
            sim = self._restore(payload["sim"])
        else:
            settle_wall = SETTLE_CHECKPOINT_WALL
            if checkpoint_wall is not None:
                settle_wall = min(checkpoint_wall, SETTLE_CHECKPOINT_WALL)
            sim, bed, surface = self.prepare(settle_wall)
            sim.take_intruder_sums()  # discard what the relaxation accumulated
            motion, velocity = motion_from_config(cfg, self.outline)
            sim.set_motion(motion, velocity, cfg.drag.spin)
            plan = self.plan(sim, bed, surface)
            recorders = self.recorders(plan)
        every, origin, steps = plan["every"], plan["start_step"], plan["steps"]
        for recorder in recorders.values():
            sim.attach(recorder, every, origin)
        if self.progress is not None:
            progress = self.progress
            report = every * max(steps // (200 * every), 1)
            sim.attach(lambda s: progress(s.step - origin, steps, "dragging"), report, origin)
        guard = _Checkpointer(
            ckpt, plan, recorders, config_text, checkpoint_every, checkpoint_wall,
            outline=self.outline.prims, clock=clock,
        )  # fmt: skip
        sim.attach(guard, every, origin)
        if cfg.drag.motion != "velocity":
            sim.attach(_TravelLimit(cfg), every, origin)
        clock.start_drag()
        with guard.signals(), contextlib.suppress(_TravelDone):
            sim.run(origin + steps - sim.step)
        clock.stop_drag()
        sim.detach_all()
        ds = self._dataset(recorders)
        spent = clock.totals()
        summary = self._summary(
            ds, sim, plan, spent["wall"], spent["wall_drag"], (spent["cpu"], spent["cpu_drag"])
        )
        ds.attrs.update(self._attrs(summary))
        path = None
        if out is not None:
            ds.attrs["output"] = summary["output"] = str(out)  # the file says where it was written
            path = write_result(ds, out)
            if ckpt is not None and ckpt.exists():
                ckpt.unlink()
        return RunResult(dataset=ds, summary=summary, path=path)

    def _dataset(self, recorders: dict[str, Recorder]) -> xr.Dataset:
        """The result dataset: every recorder's variables merged (see the README's schema)."""
        parts: list[xr.Dataset] = []
        owner: dict[str, str] = {}
        for name, rec in recorders.items():
            part = rec.dataset()
            if not isinstance(part, xr.Dataset):
                raise TypeError(f"recorder {name!r}.dataset() must return an xarray.Dataset")
            for var in part.data_vars:
                if var in owner:
                    raise ValueError(
                        f"recorders {owner[var]!r} and {name!r} both write the variable {var!r}"
                    )
                owner[str(var)] = name
            parts.append(part)
        ds = xr.merge(parts, combine_attrs="drop_conflicts")
        ds = project_forces(ds, self.cfg)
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
        surface, iy = plan["surface"], plan["iy"]
        steps = sim.step - plan["start_step"]  # fewer than planned if the travel ran out
        vx, vy, omega = sim.intruder_velocity
        x_end, y_end = sim.intruder_position
        out.update(
            motion=cfg.drag.motion,
            x_intruder=x_end,
            y_intruder=y_end,
            angle=sim.intruder_angle,
            omega=omega,
            intruder_mass=float(sim.motion.mass),
            intruder_inertia=float(sim.motion.inertia),
        )
        if cfg.drag.motion == "free":
            out.update(free_measures(ds, self.outline, surface, cfg.drag.stop_speed))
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
            cpu_s=float(cpu[0]),
            drag_cpu_s=float(cpu[1]),
            drag_wall_s=float(wall_drag),
            particle_steps_per_s=float(sim.state.n * steps / max(wall_drag, 1e-9)),
            far_field=cfg.numerics.far_field,
            **sim.far_field_stats(plan.get("far_field_start")),
            **_list_rebuilds(sim, plan),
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
        if self.custom_outline:
            attrs["intruder_outline"] = f"custom ({self.outline.name})"
        if self.bed_source is not None:
            attrs["bed_source"] = self.bed_source
        return attrs


class _TravelDone(Exception):
    """The intruder of a force, spring or free run reached the end of its allowed travel."""


class _TravelLimit:
    """Observer ending a responding intruder's run before it leaves the travel window."""

    def __init__(self, cfg: RunConfig) -> None:
        half = 0.5 * cfg.intruder.diameter
        self.x_min = half
        self.x_max = cfg.resolved_start_x() + cfg.resolved_travel()

    def __call__(self, sim: Simulation) -> None:
        x = sim.intruder_position[0]
        if not self.x_min < x < self.x_max:
            raise _TravelDone


def free_measures(ds: xr.Dataset, outline: Outline, surface: float, stop_speed: float) -> dict:
    """Penetration, stopping time and impact speed of a free run, from its time series.

    ``penetration``: the deepest the outline's lowest point went below ``surface`` (m);
    ``impact_speed``: the intruder's speed at the first sample with a grain contact;
    ``stop_time``: time from that sample to the first sample after which the speed (and
    ``|omega| * bounding radius``) stays below ``stop_speed`` (NaN if it never comes to rest).
    """
    x = ds["x_intruder"].values
    y = ds["y_intruder"].values
    ang = ds["angle"].values
    low = np.array([lowest_point(outline, a, b, c) for a, b, c in zip(x, y, ang, strict=True)])
    speed = np.hypot(ds["vx_intruder"].values, ds["vy_intruder"].values)
    moving = np.maximum(speed, np.abs(ds["omega"].values) * outline.bounding_radius)
    t = ds["time"].values
    touched = np.flatnonzero(ds["contacts"].values > 0)
    out = {
        "penetration": float(surface - low.min()) if low.size else math.nan,
        "impact_speed": math.nan,
        "stop_time": math.nan,
    }
    if touched.size:
        k0 = int(touched[0])
        out["impact_speed"] = float(speed[k0])
        above = np.flatnonzero(moving >= stop_speed)
        k1 = int(above[-1]) + 1 if above.size else 0
        if k1 < t.size:
            out["stop_time"] = float(t[max(k1, k0)] - t[k0])
    return out


class RunInterrupted(RuntimeError):
    """SIGTERM/SIGINT stopped a run; the message says where its checkpoint is."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum


_CLOCKS = ("wall", "cpu", "wall_drag", "cpu_drag")


class _RunClock:
    """Wall and CPU seconds of a run, in all and in the drag loop, summed over the processes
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
        """Seconds so far: ``wall``, ``cpu``, ``wall_drag``, ``cpu_drag``."""
        drag = self.drag_done if self.drag_done is not None else self._drag_now()
        now = (time.perf_counter() - self.wall0, time.process_time() - self.cpu0, *drag)
        return {key: self.before[key] + t for key, t in zip(_CLOCKS, now, strict=True)}


class _Checkpointer:
    """Observer writing checkpoints on a step or wall-time cadence and on SIGTERM/SIGINT."""

    def __init__(
        self,
        path,
        plan,
        recorders,
        config_text,
        every_steps,
        every_wall,
        *,
        outline=None,
        clock: _RunClock | None = None,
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
        self.outline: np.ndarray | None = outline  # the intruder's prims, checked on resume
        self.clock = clock

    def write(self, sim: Simulation) -> None:
        save_checkpoint(
            self.path,
            {
                "config": self.config_text,
                "outline": self.outline,
                "plan": self.plan,
                "recorders": {
                    name: rec.state_dict()
                    for name, rec in self.recorders.items()
                    if callable(getattr(rec, "state_dict", None))
                },
                "sim": sim.get_state(),
                "spent": self.clock.totals() if self.clock is not None else None,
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
        "drag_cpu_s",
        "drag_wall_s",
        "particle_steps_per_s",
        "far_field",
        "moving_fraction_mean",
        "frozen_events",
        "wake_events",
        "wake_rebuilds",
        "list_rebuilds",
        "output",
        "motion",
        "x_intruder",
        "y_intruder",
        "angle",
        "omega",
        "intruder_mass",
        "intruder_inertia",
        "penetration",
        "impact_speed",
        "stop_time",
    ]
    out = {k: _plain(ds.attrs[k]) for k in keys if k in ds.attrs}
    if "bed_from_cache" in out:  # NetCDF stores the boolean as 0/1
        out["bed_from_cache"] = bool(out["bed_from_cache"])
    return out


def _list_rebuilds(sim: Simulation, plan: dict[str, Any]) -> dict[str, int]:
    """Grain neighbour-list rebuilds of the drag phase: what a step's cost grows with at
    speed. Left out for a run continued from a checkpoint older than the counter."""
    start = plan.get("list_rebuilds_start")
    return {} if start is None else {"list_rebuilds": sim.rebuilds - int(start)}


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def run(
    cfg: RunConfig | None = None,
    *,
    out: str | os.PathLike[str] | None = None,
    cache: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
    resume: bool = False,
    observers: Sequence[Recorder] = (),
    bed: BedSource | None = None,
    outline: Outline | None = None,
    **overrides: Any,
) -> RunResult:
    """Run one drag experiment: ``graindrag.run(speed="103 cm/s", depth="3.75 cm", ...)``.

    ``overrides`` are flat names (``speed``, ``depth``, ``shape``, ``diameter``, ``grains``,
    ``width``, ``travel``, ``seed``, ``threads``, ``dt``) or ``section.name`` keys, over
    ``cfg``. ``observers``, ``bed`` and ``outline``: see :class:`DragExperiment`.
    """
    cfg = config_from_overrides(cfg, **overrides) if overrides or cfg is None else cfg
    exp = DragExperiment(cfg, cache=cache, progress=progress, observers=observers, bed=bed,
                         outline=outline)  # fmt: skip
    return exp.run(out, resume=resume)
