"""Several bodies in one drag run (``[[body]]``): placing them, checking they stay apart,
and their variables and summary on a ``body`` dimension.

Body 0 is the intruder (``[intruder]`` and ``[drag]``); bodies 1, 2 ... are the
``[[body]]`` tables, each a :class:`~graindrag.config.RunConfig` of its own through
:meth:`RunConfig.body_config`. A run without ``[[body]]`` never calls this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..bed import check_depth
from ..config import RunConfig
from ..intruder import Outline
from ..motion import get_mode, lowest_point, motion_axes, motion_from_config, run_steps
from ..shapes import outline_from_config
from ..simulation import Body, Simulation
from .loop import StopRun
from .planning import check_path_depth
from .results import mean_sem


@dataclass
class BodyPlan:
    """One further body: its configuration, outline and whether it is held in place."""

    index: int  # 1, 2 ...
    cfg: RunConfig
    outline: Outline
    fixed: bool
    name: str

    @property
    def label(self) -> str:
        return f"[[body]] {self.index} ({self.name})"


def body_plans(cfg: RunConfig) -> list[BodyPlan]:
    """The further bodies of ``cfg`` (empty without ``[[body]]``)."""
    return [
        BodyPlan(k, cfg.body_config(k), outline_from_config(cfg.body_config(k)),
                 cfg.body[k - 1].fixed, cfg.body_name(k))
        for k in range(1, len(cfg.body) + 1)
    ]  # fmt: skip


def check_bodies(cfg: RunConfig, bodies: list[BodyPlan], surface: float, bound: bool) -> None:
    """Each body's start and travel inside the box and the bed (``surface``: the settled
    surface, or before settling its upper bound), and apart from the others."""
    for b in bodies:
        try:
            b.cfg._check_start(b.cfg.resolved_start_x())
            if not b.fixed and get_mode(b.cfg.drag.motion).duration is None:
                travel = _travel(cfg, b)
                b.cfg._check_travel(b.cfg.resolved_start_x(), travel, 0.5 * b.cfg.intruder.extent)
            lift = _sinkage_lift(b)
            check_depth(b.cfg, b.outline, surface + lift, bound=bound)
            if not bound:
                check_path_depth(b.cfg, b.outline, surface)
        except ValueError as exc:
            raise type(exc)(f"{b.label}: {exc}") from None


def _travel(cfg: RunConfig, b: BodyPlan) -> float:
    """How far a body moving at its own ``drag.speed`` goes while the run lasts."""
    return cfg.resolved_travel() * b.cfg.drag.speed / cfg.drag.speed


def _sinkage_lift(b: BodyPlan) -> float:
    """A wheel's ``drag.depth`` is that of its lowest point (see DragExperiment)."""
    if not get_mode(b.cfg.drag.motion).depth_is_sinkage:
        return 0.0
    return -lowest_point(b.outline, 0.0, 0.0, 0.0)


def placed_bodies(bodies: list[BodyPlan], surface: float) -> list[Body]:
    """The bodies at their starts (``surface - drag.depth``), at rest until the drag."""
    out = []
    for b in bodies:
        y = surface + _sinkage_lift(b) - b.cfg.drag.depth
        out.append(Body(b.outline, (b.cfg.resolved_start_x(), y), name=b.name))
    return out


def check_apart(
    cfg: RunConfig, intruder: tuple[Outline, float, float], bodies: list[BodyPlan],
    placed: list[Body], dt: float,
) -> None:  # fmt: skip
    """Refuse bodies whose bounding circles overlap at the start, or would on the way where
    both move at constant velocities (carried or fixed); other motions are watched by the
    step loop, which stops the run with the same message."""
    duration = run_steps(cfg, dt) * dt
    outline, x0, y0 = intruder
    ex, ey, _, _ = motion_axes(cfg)
    tracks = [(x0, y0, cfg.drag.speed * ex, cfg.drag.speed * ey, outline.bounding_radius,
               get_mode(cfg.drag.motion).prescribed, "the intruder (body 0)")]  # fmt: skip
    for b, p in zip(bodies, placed, strict=True):
        bx, by, _, _ = motion_axes(b.cfg)
        v = 0.0 if b.fixed else b.cfg.drag.speed
        steady = b.fixed or (get_mode(b.cfg.drag.motion).prescribed and not b.cfg.drag.path)
        tracks.append((*p.position, v * bx, v * by, b.outline.bounding_radius, steady, b.label))
    t = np.linspace(0.0, duration, 201)
    for i, a in enumerate(tracks):
        for c in tracks[i + 1 :]:
            span = t if a[5] and c[5] else t[:1]
            dx = (a[0] - c[0]) + (a[2] - c[2]) * span
            dy = (a[1] - c[1]) + (a[3] - c[3]) * span
            inside = np.flatnonzero(np.hypot(dx, dy) < a[4] + c[4])
            if inside.size:  # the first sampled moment they are within reach
                k = int(inside[0])
                d = float(math.hypot(dx[k], dy[k]))
                raise ValueError(
                    f"{a[6]} and {c[6]} come within {d:.4g} m of each other at t = "
                    f"{span[k]:.4g} s, inside their bounding radii {a[4]:.4g} + {c[4]:.4g} m: "
                    "contacts between bodies are not modelled; place them further apart "
                    "(drag.start_x, drag.depth) or change their motions"
                )


class BodyLeftTheBox(StopRun):
    """A further body that responds to forces reached a wall or the floor."""


class InsideBox:
    """Watcher ending the run when a further body that is not carried (pushed, free, a
    wheel) reaches the side walls or the floor, as the intruder's travel window does: bodies
    do not touch the walls, so it would pass through them."""

    def __init__(self, cfg: RunConfig, bodies: list[BodyPlan]) -> None:
        self.width = cfg.container.width
        self.reach = [b.outline.bounding_radius for b in bodies]

    def __call__(self, sim: Simulation) -> None:
        for k, reach in enumerate(self.reach):
            x, y = sim.body_pose(k + 1)[:2]
            if not (reach < x < self.width - reach and y > reach):
                raise BodyLeftTheBox


def start_bodies(sim: Simulation, bodies: list[BodyPlan]) -> None:
    """Start each body's motion (a fixed body stays where it is)."""
    for b in bodies:
        motion, velocity = motion_from_config(b.cfg, b.outline)
        if b.fixed:
            sim.set_body_motion(b.index, motion, (0.0, 0.0), 0.0)
        else:
            sim.set_body_motion(b.index, motion, velocity, b.cfg.drag.spin)


def restore_motions(sim: Simulation, bodies: list[BodyPlan]) -> None:
    """The bodies' motion objects of a run resumed from a checkpoint (its arrays hold the
    motion state)."""
    sim.body_motions = [motion_from_config(b.cfg, b.outline)[0] for b in bodies]


def body_variables(
    ds: xr.Dataset, cfg: RunConfig, outline: Outline, bodies: list[BodyPlan]
) -> xr.Dataset:
    """Put the intruder (``outline``) in front of the bodies' variables as body 0 and add
    each body's drag and lift along its own motion (``body_drag``, ``body_lift``), names
    (``body_name``) and outlines in its own frame (``body_outline_x``, ``_y``, NaN after a
    body's last point). Forces are those of the grains on the body."""
    ex, ey, lx, ly = motion_axes(cfg)
    fx0 = -ds["drag"].values * ex + ds["lift"].values * lx
    fy0 = -ds["drag"].values * ey + ds["lift"].values * ly
    first = {
        "fx": fx0, "fy": fy0, "torque": ds["torque"].values, "contacts": ds["contacts"].values,
        "x": ds["x_intruder"].values, "y": ds["y_intruder"].values, "angle": ds["angle"].values,
        "vx": ds["vx_intruder"].values, "vy": ds["vy_intruder"].values,
        "omega": ds["omega"].values,
    }  # fmt: skip
    new: dict[str, Any] = {}
    for name, row in first.items():
        var = ds[f"body_{name}"]
        new[f"body_{name}"] = (("body", "time"), np.vstack([row, var.values]), var.attrs)
    pfx = -ds["profile_drag"].values * ex + ds["profile_lift"].values * lx
    pfy = -ds["profile_drag"].values * ey + ds["profile_lift"].values * ly
    pn = ds["profile_contacts"].values
    for name, first_p in (("fx", pfx), ("fy", pfy), ("contacts", pn)):
        var = ds[f"body_profile_{name}"]
        new[f"body_profile_{name}"] = (
            ("body", "time", "phi"), np.concatenate([first_p[None], var.values]), var.attrs
        )  # fmt: skip
    out = ds.drop_vars([*new, "body"]).assign(new)
    out = out.assign_coords(body=("body", np.arange(len(bodies) + 1)))
    axes = [(ex, ey, lx, ly)] + [motion_axes(b.cfg) for b in bodies]
    e = np.array(axes)
    fx, fy = out["body_fx"].values, out["body_fy"].values
    drag = -(fx * e[:, 0:1] + fy * e[:, 1:2])
    lift = fx * e[:, 2:3] + fy * e[:, 3:4]
    out["body_drag"] = (("body", "time"), drag, {"units": "N", "long_name": "drag along its V"})
    out["body_lift"] = (("body", "time"), lift, {"units": "N", "long_name": "lift, V + 90 deg"})
    names = [cfg.body_name(k) for k in range(len(bodies) + 1)]
    out["body_name"] = ("body", np.array(names, dtype=object))
    rings = [o.boundary_points(200) for o in [outline, *(b.outline for b in bodies)]]
    pts = np.full((len(rings), max(len(r) for r in rings), 2), np.nan)  # NaN-padded
    for k, ring in enumerate(rings):
        pts[k, : len(ring)] = ring
    for j, axis in enumerate("xy"):
        attrs = {"units": "m", "long_name": "outline, body frame"}
        out[f"body_outline_{axis}"] = (("body", "body_outline_point"), pts[:, :, j], attrs)
    return out


#: The per-body series whose means and errors the summary holds (``body<k>_<name>_mean``).
BODY_SUMMARY_SERIES = ("drag", "lift", "fx", "fy", "torque", "contacts")


def body_summary(ds: xr.Dataset, mask: np.ndarray, blocks: int) -> dict[str, Any]:
    """``bodies`` (their number, the intruder included) and, for bodies 1, 2 ...,
    ``body<k>_<series>_mean`` / ``_sem`` over the averaged samples and the final pose
    ``body<k>_x``, ``body<k>_y``."""
    count = int(ds.sizes["body"])
    out: dict[str, Any] = {"bodies": count}
    for k in range(1, count):
        for name in BODY_SUMMARY_SERIES:
            values = ds[f"body_{name}"].values[k][mask]
            mean, sem = mean_sem(values, blocks)
            out[f"body{k}_{name}_mean"] = float(mean)
            out[f"body{k}_{name}_sem"] = float(sem)
        out[f"body{k}_x"] = float(ds["body_x"].values[k][-1]) if ds.sizes["time"] else math.nan
        out[f"body{k}_y"] = float(ds["body_y"].values[k][-1]) if ds.sizes["time"] else math.nan
    return out
