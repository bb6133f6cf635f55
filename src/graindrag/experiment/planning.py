"""Planning a run before it starts: the time step, the drag's step count and sample and
snapshot schedules (what :meth:`DragExperiment.plan` fixes), and the path's end in the bed.

The transient (``measure.transient``, default ``min(4 d_I, travel / 2)``) and the travel are
resolved by :class:`~graindrag.config.RunConfig`; the drag's duration is
:func:`graindrag.motion.run_steps`.
"""

from __future__ import annotations

import math
from typing import Any

from ..bed import BedError, depth_limits
from ..config import RunConfig, dt_speed_of
from ..intruder import Outline
from ..motion import get_mode, run_steps
from ..simulation import Simulation, auto_dt, check_dt


def dt_speed(cfg: RunConfig) -> float:
    """Relative speed at which the drag step's t_c is taken: ``numerics.dt_speed`` or
    max(2 V, 1 m/s). The step rule and the Simulation's step guard both use it."""
    return dt_speed_of(cfg)


def step_dt(cfg: RunConfig, speed: float) -> float:
    """A protocol's step: explicit ``numerics.dt`` (checked against t_c at ``speed``), or
    t_c / ``numerics.dt_fraction`` for two of the lightest grains meeting at ``speed``."""
    m_small = cfg.grains.lightest_mass
    if cfg.numerics.dt == "auto":
        return auto_dt(m_small, cfg.contact.kappa, speed, cfg.numerics.dt_fraction)
    dt = float(cfg.numerics.dt)
    check_dt(dt, m_small, cfg.contact.kappa, speed)
    return dt


def drag_dt(cfg: RunConfig) -> float:
    """Drag-phase step: explicit, or t_c/dt_fraction at :func:`dt_speed`."""
    return step_dt(cfg, dt_speed(cfg))


def check_path_depth(cfg: RunConfig, outline: Outline, surface: float) -> None:
    """Refuse a path whose END leaves the bed: the depth there must be in the start's range.
    A prescribed path (``drag.motion = "path"``) must not go deeper than the start may."""
    lo, hi = depth_limits(cfg, outline, surface)
    if get_mode(cfg.drag.motion).duration is not None and cfg.drag.path:
        from ..trajectory import build_path, deepest_depth

        deepest = deepest_depth(cfg, *build_path(cfg))
        if deepest > hi:
            raise BedError(
                f"drag.path leaves the box: it takes the reference point to depth "
                f"{deepest:.4g} m, below the {hi:.4g} m the bed allows (the intruder stays two "
                "grain diameters off the floor): a shallower path, or a deeper bed"
            )
    if cfg.drag.direction == 0.0:
        return
    end = cfg.drag.depth - cfg.resolved_travel() * math.sin(cfg.drag.direction)
    if not lo < end <= hi:
        raise BedError(
            f"drag.travel={cfg.resolved_travel():g} m in drag.direction="
            f"{cfg.drag.direction:g} rad from drag.depth={cfg.drag.depth:g} m ends at depth "
            f"{end:.4g} m, outside ({lo:g}, {hi:.4g}] m: the intruder would leave the bed "
            "(shorten drag.travel, or change the depth)"
        )


def snapshot_samples(cfg: RunConfig, dt: float, samples: int, every: int) -> list[int]:
    """Indices (1..samples) of the samples that store a configuration: one at each
    ``measure.snapshot_every`` of travel (the nearest sample), else ``measure.snapshots``
    evenly spaced ending at the last sample."""
    spacing = cfg.measure.snapshot_every
    if spacing is None:
        n_snap = cfg.measure.snapshots
        return sorted({max(1, round(samples * (k + 1) / n_snap)) for k in range(n_snap)})
    sample_travel = every * dt * cfg.drag.speed
    count = int(math.floor(cfg.resolved_travel() / spacing * (1 + 1e-9)))
    wanted = (round(j * spacing / sample_travel) for j in range(1, count + 1))
    return sorted({min(samples, max(1, k)) for k in wanted})


def drag_plan(
    cfg: RunConfig, dt: float, sim: Simulation, surface: float, bed_from_cache: bool
) -> dict[str, Any]:
    """Step counts and schedules of the drag phase, fixed when it starts (from ``sim``'s
    step, time and intruder position then); a checkpoint stores it as is."""
    steps = run_steps(cfg, dt)
    every = max(int(round(cfg.resolved_sample_interval() / dt)), 1)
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
        "bed_from_cache": bed_from_cache,
        "snap_steps": [start + every * k for k in snapshot_samples(cfg, dt, samples, every)],
    }
