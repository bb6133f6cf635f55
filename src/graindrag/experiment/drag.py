"""The drag protocol: an intruder carried (or pushed) along a straight path through the bed.

The intruder starts at ``x = drag.start_x`` (default 1.5 d_I from the wall it leaves) and
``y = surface - depth`` (see :mod:`graindrag.bed` for the surface and the insertion
procedure), then moves at the constant speed ``drag.speed`` in the direction
``drag.direction`` (default +x), without rotating, for ``drag.travel`` (default
270 d_small). Drag is the force component opposite to the velocity, lift the component along
the velocity turned by +90 deg (for the default +x motion: the vertical force, up > 0); see
:func:`~graindrag.motion.motion_axes`. Time averages exclude the first ``measure.transient``
of travel and carry a standard error from block averaging (``measure.block_count`` blocks).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from ..bed import (
    SETTLE_CHECKPOINT_WALL,
    BedError,
    SettledBed,
    carve,
    check_depth,
    free_surface_height,
    surface_upper_bound,
)
from ..config import RunConfig
from ..measure import FlowField, IntruderRecorder, Recorder, SnapshotRecorder, WallRecorder
from ..measure.bodies import BodiesRecorder
from ..measure.cg import CoarseGrainedField, default_width
from ..motion import get_mode, lowest_point, motion_from_config
from ..physics import froude, hertz_contact_time
from ..simulation import Simulation
from . import bodies as multi
from .base import Experiment, Observer
from .loop import StopRun
from .planning import check_path_depth, drag_plan, dt_speed, snapshot_samples
from .results import (
    SUMMARY_SERIES,
    _list_rebuilds,
    free_measures,
    mean_sem,
    project_forces,
    wall_averages,
    wall_summary,
    wheel_measures,
)


class _TravelDone(StopRun):
    """The intruder of a force, spring or free run reached the end of its allowed travel."""


class _TravelLimit:
    """Watcher ending a responding intruder's run before it leaves the travel window."""

    def __init__(self, cfg: RunConfig) -> None:
        half = 0.5 * cfg.intruder.diameter
        self.x_min = half
        self.x_max = cfg.resolved_start_x() + cfg.resolved_travel()

    def __call__(self, sim: Simulation) -> None:
        x = sim.intruder_position[0]
        if not self.x_min < x < self.x_max:
            raise _TravelDone


def _responds(cfg: RunConfig) -> bool:
    """Whether the body of ``cfg`` moves under forces along an open path (force, spring,
    free): not carried at a velocity, not on a path or a wheel's run of known duration."""
    spec = get_mode(cfg.drag.motion)
    return not (spec.prescribed or spec.duration is not None)


class DragExperiment(Experiment):
    """A drag run described by a :class:`RunConfig`; ``run()`` executes it.

    ``observers``: your own recorders (see :mod:`graindrag.measure.protocol`), called every
    sample after the built-in ones; their variables go into the result. ``bed``: a
    :class:`~graindrag.bed.SettledBed` (e.g. from :func:`~graindrag.bed.bed_from_arrays`) or
    the path of one written by :func:`~graindrag.bed.save_bed`, used instead of generating
    and settling ``cfg.bed`` (``bed.insertion`` must then be ``carve``). ``outline``: an
    :class:`~graindrag.intruder.Outline` used instead of ``cfg.intruder``'s shape
    (``intruder.diameter`` stays the reference length: default start_x, transient, Froude).
    """

    name = "drag"
    title = "graindrag drag run"
    source = "graindrag 2D soft-sphere DEM (Potiguar & Ding, PRE 88, 012204 (2013))"

    def check_setup(self) -> None:
        """A given bed needs carving; the intruder's depth and path must fit the bed (its
        surface, or before settling the highest it can settle to)."""
        cfg = self.cfg
        self.bodies = multi.body_plans(cfg)
        if self.bed is not None and cfg.bed.insertion != "carve":
            raise BedError(
                "a given bed needs bed.insertion='carve' (settle_with settles a new bed "
                f"around the intruder), got {cfg.bed.insertion!r}"
            )
        lift = self._sinkage_lift()
        if self.bed is not None:
            check_depth(cfg, self.outline, self.bed.surface_height + lift)
            check_path_depth(cfg, self.outline, self.bed.surface_height)
            multi.check_bodies(cfg, self.bodies, self.bed.surface_height, bound=False)
        else:
            bound = surface_upper_bound(cfg)
            check_depth(cfg, self.outline, bound + lift, bound=True)  # before settling
            check_path_depth(cfg, self.outline, bound)
            multi.check_bodies(cfg, self.bodies, bound, bound=True)

    def _sinkage_lift(self) -> float:
        """How far above ``surface - drag.depth`` the reference point goes: the depth of the
        outline's lowest point below it where the mode's ``drag.depth`` is that point's (a
        wheel's initial sinkage), else 0. Depth checks see the surface raised by as much."""
        if not get_mode(self.cfg.drag.motion).depth_is_sinkage:
            return 0.0
        return -lowest_point(self.outline, 0.0, 0.0, 0.0)

    @classmethod
    def check_config(cls, cfg: RunConfig) -> None:
        """The drag path's own checks: travel within the walls, snapshot spacing and
        transient within the travel (:meth:`RunConfig.check_drag_path`)."""
        cfg.check_drag_path()

    def step_speed(self) -> float:
        return dt_speed(self.cfg)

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
        base = self.settled(settle_checkpoint_wall)
        lift0 = self._sinkage_lift()  # drag.depth of a wheel: its bottom's
        placed: list[Any] = []  # the further bodies ([[body]]), carved out with the intruder
        if cfg.bed.insertion == "carve":
            iy = check_depth(cfg, self.outline, base.surface_height + lift0)
            check_path_depth(cfg, self.outline, base.surface_height)
            state = carve(base.state, self.outline, x0, iy)
            bed = base
            multi.check_bodies(cfg, self.bodies, base.surface_height, bound=False)
            placed = multi.placed_bodies(self.bodies, base.surface_height)
            multi.check_apart(cfg, (self.outline, x0, iy), self.bodies, placed, self.dt)
            for b, p in zip(self.bodies, placed, strict=True):
                state = carve(state, b.outline, *p.position)
        else:
            lift = self.outline.area / cfg.container.width
            iy = check_depth(cfg, self.outline, base.surface_height + lift + lift0)
            bed = self.settled(settle_checkpoint_wall, intruder=(self.outline, x0, iy))
            state = bed.state.copy()
        sim = self._simulation(state, (x0, iy), **self._body_kwargs(placed))
        if cfg.bed.insertion == "carve" and cfg.bed.relax_time > 0:
            sim.run(int(math.ceil(cfg.bed.relax_time / self.dt)))
        surface = free_surface_height(sim.state, cfg.container.width, cfg.bed.surface_column)
        return sim, bed, surface

    def _body_kwargs(self, placed: list[Any]) -> dict[str, Any]:
        """The Simulation's ``bodies`` argument: none for one body (today's call)."""
        return {"bodies": placed} if placed else {}

    def _restore(self, saved: dict[str, Any]) -> Simulation:
        """:meth:`Experiment._restore`, with the further bodies (their arrays are saved)."""
        if not self.bodies:
            return super()._restore(saved)
        from ..simulation import Body
        from ..state import GrainState

        state = GrainState(saved["dyn"], saved["prop"], saved["ids"])
        bodies = [Body(b.outline, (0.0, 0.0), name=b.name) for b in self.bodies]
        sim = self._simulation(state, (0.0, 0.0), bodies=bodies)
        sim.motion = motion_from_config(self.cfg, self.outline)[0]
        multi.restore_motions(sim, self.bodies)
        sim.set_state(saved)
        return sim

    def plan(self, sim: Simulation, bed: SettledBed, surface: float) -> dict[str, Any]:
        """Step counts and schedules of the drag phase, fixed when it starts."""
        return drag_plan(self.cfg, self.dt, sim, surface, bed.from_cache)

    def _snapshot_samples(self, samples: int, every: int) -> list[int]:
        """See :func:`~graindrag.experiment.planning.snapshot_samples`."""
        return snapshot_samples(self.cfg, self.dt, samples, every)

    def start(self, settle_wall: float | None) -> tuple[Simulation, dict[str, Any]]:
        cfg = self.cfg
        sim, bed, surface = self.prepare(settle_wall)
        sim.take_intruder_sums()  # discard what the relaxation accumulated
        motion, velocity = motion_from_config(cfg, self.outline)
        sim.set_motion(motion, velocity, cfg.drag.spin)
        for k in range(1, sim.body_count):
            sim.take_body_sums(k)
        multi.start_bodies(sim, self.bodies)
        return sim, self.plan(sim, bed, surface)

    def builtin_recorders(self, plan: dict[str, Any]) -> dict[str, Recorder]:
        """Forces and profiles, flow fields (after the transient), snapshots."""
        cfg = self.cfg
        t0 = plan["t0"]
        transient_time = cfg.resolved_transient() / cfg.drag.speed
        return {
            "forces": IntruderRecorder(
                self.outline.face_names, cfg.measure.profile_bins, t0, plan["x_start"], plan["iy"]
            ),
            "flow": FlowField(
                cfg.measure.field_window, cfg.measure.field_cell, t0 + transient_time
            ),
            "snaps": SnapshotRecorder(plan["snap_steps"], t0),
            "walls": WallRecorder(
                cfg.container.width,
                plan["surface"] + 5.0 * cfg.grains.largest_diameter,
                cfg.measure.wall_bin,
                t0,
            ),  # fmt: skip
            **self._cg_recorder(plan, t0 + transient_time),
            **self._bodies_recorder(t0),
        }

    def _bodies_recorder(self, t0: float) -> dict[str, Recorder]:
        """The further bodies' forces and poses (``[[body]]``), or nothing for one body."""
        if not self.bodies:
            return {}
        return {"bodies": BodiesRecorder(len(self.bodies), self.cfg.measure.profile_bins, t0)}

    def _cg_recorder(self, plan: dict[str, Any], start_time: float) -> dict[str, Recorder]:
        """The coarse-grained fields (``measure.cg``), or nothing when they are off."""
        cfg = self.cfg
        m = cfg.measure
        if not m.cg:
            return {}
        g = cfg.grains
        return {
            "cg": CoarseGrainedField(
                m.cg_window,
                m.cg_cell,
                m.cg_width if m.cg_width is not None else default_width(g.d_mean),
                start_time,
                every=m.cg_every,
                kernel=m.cg_kernel,
                frame=m.cg_frame,
                surface=plan["surface"] if m.cg_surface else None,
                gravity=cfg.container.gravity,
            )
        }

    def watchers(self, plan: dict[str, Any], recorders: dict[str, Recorder]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if _responds(self.cfg):  # a path is checked up front
            out["travel"] = _TravelLimit(self.cfg)
        if any(not b.fixed and _responds(b.cfg) for b in self.bodies):
            out["bodies_inside"] = multi.InsideBox(self.cfg, self.bodies)
        return out

    def report(self, plan: dict[str, Any]) -> tuple[Observer, int] | None:
        if self.progress is None:
            return None
        progress = self.progress
        every, origin, steps = plan["every"], plan["start_step"], plan["steps"]
        interval = every * max(steps // (200 * every), 1)
        return (lambda s: progress(s.step - origin, steps, "dragging")), interval

    def derive(self, ds: xr.Dataset) -> xr.Dataset:
        """Drag and lift along the motion, and the samples used in averages."""
        ds = project_forces(ds, self.cfg)
        in_avg = (ds["displacement"].values >= self.cfg.resolved_transient()).astype(np.int8)
        ds["in_average"] = ("time", in_avg, {"units": "1", "long_name": "used in averages"})
        if self.bodies:
            ds = multi.body_variables(ds, self.cfg, self.outline, self.bodies)
        return wall_averages(ds)

    # ------------------------------------------------------------------ reporting
    def summarise(
        self, ds: xr.Dataset, sim: Simulation, plan: dict[str, Any], spent: dict[str, float]
    ) -> dict[str, Any]:
        cfg = self.cfg
        mask = ds["in_average"].values == 1
        out: dict[str, Any] = {}
        for name in SUMMARY_SERIES:
            mean, sem = mean_sem(ds[name].values[mask], cfg.measure.block_count)
            out[f"{name}_mean"] = float(mean)
            out[f"{name}_sem"] = float(sem)
        out.update(wall_summary(ds, mask, cfg.measure.block_count))
        if self.bodies:
            out.update(multi.body_summary(ds, mask, cfg.measure.block_count))
        m_small = cfg.grains.lightest_mass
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
        if cfg.drag.motion == "wheel":
            out.update(wheel_measures(ds, cfg, surface, mask))
        wall_drag = spent["wall_drag"]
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
            wall_s=float(spent["wall"]),
            cpu_s=float(spent["cpu"]),
            drag_cpu_s=float(spent["cpu_drag"]),
            drag_wall_s=float(wall_drag),
            particle_steps_per_s=float(sim.state.n * steps / max(wall_drag, 1e-9)),
            far_field=cfg.numerics.far_field,
            **sim.far_field_stats(plan.get("far_field_start")),
            **_list_rebuilds(sim, plan),
            output=None,
        )
        return out
