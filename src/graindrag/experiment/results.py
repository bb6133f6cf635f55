"""What a run returns and writes: the summary's series and keys, the file's attributes, and
measures derived from the time series (drag and lift along the motion, free-run measures).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .. import __version__
from ..analysis.blocking import block_mean_sem
from ..config import RunConfig, flatten_for_attrs
from ..intruder import Outline
from ..io import FORMAT_VERSION
from ..motion import lowest_point, motion_axes
from ..simulation import Simulation


@dataclass
class RunResult:
    """What a run produced: the dataset, its one-line summary and where it was written."""

    dataset: xr.Dataset
    summary: dict[str, Any]
    path: Path | None = None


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

#: the drag summary's keys besides the series' ``<name>_mean`` / ``<name>_sem``
#: The single-wheel test's summary keys (:func:`wheel_measures`).
WHEEL_SUMMARY_KEYS = ("slip", "sinkage_mean", "sinkage_sem", "drawbar_mean", "drawbar_sem")
#: The walls' summary keys (:func:`wall_summary`).
WALL_SUMMARY_KEYS = tuple(
    f"wall_{w}_{c}_{k}" for w in ("floor", "left", "right") for c in ("fx", "fy")
    for k in ("mean", "sem")
)  # fmt: skip
DRAG_SUMMARY_KEYS = (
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
)


def mean_sem(values: np.ndarray, blocks: int) -> tuple[float, float]:
    """Block-average mean and standard error; NaN error when too few samples for 2 blocks."""
    if values.size >= blocks:
        return block_mean_sem(values, blocks)
    if values.size >= 4:
        return block_mean_sem(values, 2)
    mean = float(np.mean(values)) if values.size else math.nan
    return mean, math.nan


def wheel_measures(
    ds: xr.Dataset, cfg: RunConfig, surface: float, mask: np.ndarray
) -> dict[str, float]:
    """The single-wheel test's measures over the averaged samples: ``slip`` (s = 1 - V /
    (omega R), R the rim radius d/2), ``sinkage_mean``/``_sem`` (the rim's lowest point below
    the surface: surface - (y - R)), ``drawbar_mean``/``_sem`` (the grains' horizontal force
    on the wheel along +x, the net traction) and ``torque_mean`` (the summary's: the grains'
    torque about the axle, counter-clockwise, equal to the driving torque in the sense of
    rolling along +x)."""
    from ..trajectory import wheel_slip

    blocks = cfg.measure.block_count
    r = 0.5 * cfg.intruder.diameter
    sinkage = surface - (ds["y_intruder"].values - r)
    s_mean, s_sem = mean_sem(sinkage[mask], blocks)
    d_mean, d_sem = mean_sem(-ds["drag"].values[mask], blocks)
    return {
        "slip": wheel_slip(cfg),
        "sinkage_mean": float(s_mean),
        "sinkage_sem": float(s_sem),
        "drawbar_mean": float(d_mean),
        "drawbar_sem": float(d_sem),
    }


def wall_averages(ds: xr.Dataset) -> xr.Dataset:
    """The walls' load profiles averaged over the samples with ``in_average = 1``
    (``wall_load_floor_mean`` ...; NaN without such samples). Unchanged without walls."""
    if "wall_load_floor" not in ds:
        return ds
    used = ds["in_average"].values == 1
    for name in ("wall_load_floor", "wall_load_left", "wall_load_right"):
        var = ds[name]
        with np.errstate(invalid="ignore"):
            mean = var.values[used].mean(axis=0) if used.any() else np.full(var.shape[1], np.nan)
        ds[f"{name}_mean"] = (var.dims[1:], mean, {**var.attrs, "long_name": "time average"})
    return ds


def wall_summary(ds: xr.Dataset, mask: np.ndarray, blocks: int) -> dict[str, float]:
    """``wall_<floor|left|right>_<fx|fy>_<mean|sem>``: the time average of the grains' force
    on each wall over the averaged samples, with its block standard error."""
    out: dict[str, float] = {}
    if "wall_fx" not in ds:
        return out
    for k, wall in enumerate(ds["wall"].values):
        for comp in ("fx", "fy"):
            mean, sem = mean_sem(ds[f"wall_{comp}"].values[mask, k], blocks)
            out[f"wall_{wall}_{comp}_mean"] = float(mean)
            out[f"wall_{wall}_{comp}_sem"] = float(sem)
    return out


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


def result_attrs(
    title: str, source: str | None, summary: dict[str, Any], cfg: RunConfig
) -> dict[str, Any]:
    """A result file's global attributes: CF header, the summary (booleans as 0/1, None
    left out) and the flattened configuration as ``config.<section>.<name>``."""
    attrs: dict[str, Any] = {
        "title": title,
        "Conventions": "CF-1.10",
        "graindrag_version": __version__,
        "format_version": FORMAT_VERSION,
    }
    if source is not None:
        attrs["source"] = source
    for key, value in summary.items():
        if value is None:
            continue
        attrs[key] = int(value) if isinstance(value, bool) else value
    attrs.update({f"config.{k}": v for k, v in flatten_for_attrs(cfg).items()})
    # what the config resolves to, for readers that cannot rebuild it (species, materials)
    attrs["grain_d_mean"] = cfg.grains.d_mean
    attrs["grain_m_mean"] = cfg.grains.m_mean
    attrs["contact_sigma"] = str(list(cfg.contact.row_damping(cfg.grains.m_mean)))
    return attrs


def summary_from_attrs(
    ds: xr.Dataset,
    keys: Iterable[str] | None = None,
    booleans: Iterable[str] = ("bed_from_cache",),
    defaults: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The run summary stored in a result file's attributes: ``keys`` (default: the drag
    summary's) in their order, with ``booleans`` turned back from NetCDF's 0/1; a key the
    file lacks takes its value from ``defaults`` if there, else is left out."""
    if keys is None:
        keys = [f"{n}_{k}" for n in SUMMARY_SERIES for k in ("mean", "sem")]
        keys += DRAG_SUMMARY_KEYS + WALL_SUMMARY_KEYS + WHEEL_SUMMARY_KEYS
        # the further bodies' ([[body]]): bodies, body<k>_<series>_mean ...
        keys += [k for k in ds.attrs if k == "bodies" or re.match(r"body\d+_", str(k))]
    defaults = defaults or {}
    out = {
        k: _plain(ds.attrs[k]) if k in ds.attrs else defaults[k]
        for k in keys
        if k in ds.attrs or k in defaults
    }
    for key in booleans:
        if key in out:
            out[key] = bool(out[key])
    return out


def _list_rebuilds(sim: Simulation, plan: dict[str, Any]) -> dict[str, int]:
    """Grain neighbour-list rebuilds of the drag phase: what a step's cost grows with at
    speed. Left out for a run continued from a checkpoint older than the counter."""
    start = plan.get("list_rebuilds_start")
    return {} if start is None else {"list_rebuilds": sim.rebuilds - int(start)}


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value
