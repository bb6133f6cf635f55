"""Figures of one run's result dataset, in the style of Potiguar & Ding, PRE 88, 012204 (2013).

Every function builds a :class:`matplotlib.figure.Figure` directly (no pyplot, so no global
state and no display needed; saving uses matplotlib's file canvases). Lengths are shown in cm
like the paper; forces in N; angles as phi/pi with 0 the leading point.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure, SubFigure
from matplotlib.gridspec import SubplotSpec
from matplotlib.patches import Polygon

from .analysis.blocking import block_mean_sem

__all__ = [
    "demo_figure",
    "plot_fields",
    "plot_profiles",
    "plot_snapshot",
    "plot_time_series",
    "save",
]

CM = 100.0  # m -> cm
#: Default snapshot window width (m): the paper's snapshots show ~30 cm around the intruder.
SNAPSHOT_WIDTH = 0.30
PNG_DPI = 150
#: Most velocity arrows drawn along each axis of a flow-field figure.
ARROWS_PER_AXIS = 24
INTRUDER_COLOR = "0.25"
#: What a snapshot's grains can be coloured by.
COLOR_BY = ("force", "speed", "spin")
TRANSIENT_COLOR = "0.85"
PROFILE_SERIES = (
    ("profile_drag", r"$\langle R(\phi)\rangle$ (N)", "C0"),
    ("profile_lift", r"$\langle L(\phi)\rangle$ (N)", "C3"),
    ("profile_contacts", r"$\langle N(\phi)\rangle$", "C2"),
)

Canvas = Figure | SubFigure


def _title(ds: xr.Dataset) -> str:
    """A title like ``circle, V = 61.7 cm/s, D = 7.5 cm`` from the summary attrs present."""
    parts = []
    if "shape" in ds.attrs:
        parts.append(str(ds.attrs["shape"]).replace("_", " "))
    if "speed" in ds.attrs:
        parts.append(f"V = {CM * float(ds.attrs['speed']):.3g} cm/s")
    if "depth" in ds.attrs:
        parts.append(f"D = {CM * float(ds.attrs['depth']):.3g} cm")
    return ", ".join(parts)


def _average_mask(ds: xr.Dataset) -> np.ndarray:
    """Samples used for time averages; all samples if the run never left the transient."""
    mask = ds["in_average"].values == 1 if "in_average" in ds else np.ones(ds.sizes["time"], bool)
    return mask if mask.any() else np.ones_like(mask, dtype=bool)


def _mean_sem(ds: xr.Dataset, name: str) -> tuple[float, float]:
    """The stored ``<name>_mean``/``<name>_sem``, else the 10-block estimate over averages."""
    if f"{name}_mean" in ds.attrs and f"{name}_sem" in ds.attrs:
        return float(ds.attrs[f"{name}_mean"]), float(ds.attrs[f"{name}_sem"])
    values = ds[name].values[_average_mask(ds)]
    return block_mean_sem(values, min(10, max(2, values.size)))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of the contiguous True runs of a boolean array."""
    padded = np.concatenate([[False], mask.astype(bool), [False]])
    change = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(change[::2], change[1::2], strict=True)]


def _draw_time_series(fig: Canvas, ds: xr.Dataset) -> list[Axes]:
    """Drag (top) and lift (bottom) vs displacement with transient shading and mean +- sem."""
    ax_drag, ax_lift = fig.subplots(2, 1, sharex=True)
    disp = CM * ds["displacement"].values
    excluded = ds["in_average"].values == 0 if "in_average" in ds else np.zeros(disp.size, bool)
    for ax, name, label, color in (
        (ax_drag, "drag", r"drag $R$ (N)", "C0"),
        (ax_lift, "lift", r"lift $L$ (N)", "C3"),
    ):
        for k, (first, last) in enumerate(_runs(excluded)):
            # a sample covers the interval that ends at its displacement
            start = disp[first - 1] if first > 0 else 0.0
            span_label = "excluded from averages" if k == 0 else None
            ax.axvspan(start, disp[last], color=TRANSIENT_COLOR, lw=0, label=span_label)
        ax.plot(disp, ds[name].values, color=color, lw=0.8, label=name)
        mean, sem = _mean_sem(ds, name)
        ax.axhspan(mean - sem, mean + sem, color="k", alpha=0.2, lw=0)
        ax.axhline(mean, color="k", lw=1.0, ls="--", label=f"mean {mean:.3g} ± {sem:.2g} N")
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize="small", frameon=False)
    ax_lift.axhline(0.0, color="0.5", lw=0.5)
    ax_lift.set_xlabel("displacement (cm)")
    ax_drag.set_title(_title(ds), fontsize="medium")
    return [ax_drag, ax_lift]


def outline_patch(ds: xr.Dataset, x0: float, y0: float, **kwargs: object) -> Polygon:
    """The intruder outline as a filled polygon, translated to (x0, y0) [m], in cm."""
    x = ds["intruder_outline_x"].values + x0
    y = ds["intruder_outline_y"].values + y0
    xy = np.column_stack([x, y])
    return Polygon(CM * xy, closed=True, **kwargs)


def _further_bodies(ds: xr.Dataset, time: float) -> list[Polygon]:
    """The outlines of bodies 1, 2 ... (``[[body]]``) where they were at the sample nearest
    ``time``, turned by their angles; none for one body."""
    if "body_outline_x" not in ds or ds.sizes.get("time", 0) == 0:
        return []
    k = int(np.argmin(np.abs(ds["time"].values - time)))
    out = []
    for b in range(1, ds.sizes["body"]):
        a = float(ds["body_angle"].values[b, k])
        ox, oy = ds["body_outline_x"].values[b], ds["body_outline_y"].values[b]
        ox, oy = ox[np.isfinite(ox)], oy[np.isfinite(oy)]  # outlines are NaN-padded
        x = ds["body_x"].values[b, k] + math.cos(a) * ox - math.sin(a) * oy
        y = ds["body_y"].values[b, k] + math.sin(a) * ox + math.cos(a) * oy
        out.append(Polygon(CM * np.column_stack([x, y]), closed=True, facecolor=INTRUDER_COLOR,
                           edgecolor="k", zorder=3))  # fmt: skip
    return out


def _window_mask(
    x: np.ndarray,
    y: np.ndarray,
    r: np.ndarray,
    ix: float,
    iy: float,
    window: tuple[float, float] | None,
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Grains touching the window and the window's (x0, x1, y0, y1) limits [m]."""
    if window is None:
        if x.size == 0:
            return np.zeros(0, bool), (ix - 0.5 * SNAPSHOT_WIDTH, ix + 0.5 * SNAPSHOT_WIDTH, 0, iy)
        lo, hi = float(np.min(x - r)), float(np.max(x + r))
        if hi - lo > SNAPSHOT_WIDTH:  # wide bed: 30 cm around the intruder, kept inside it
            lo = min(max(lo, ix - 0.5 * SNAPSHOT_WIDTH), hi - SNAPSHOT_WIDTH)
            hi = lo + SNAPSHOT_WIDTH
        limits = (lo, hi, min(0.0, float(np.min(y - r))), float(np.max(y + r)))
    else:
        w, h = (float(v) for v in window)
        if not (w > 0.0 and h > 0.0):
            raise ValueError(f"window must be (width, height) > 0 in m, got {window}")
        limits = (ix - 0.5 * w, ix + 0.5 * w, iy - 0.5 * h, iy + 0.5 * h)
    x0, x1, y0, y1 = limits
    mask = (x + r >= x0) & (x - r <= x1) & (y + r >= y0) & (y - r <= y1)
    return mask, limits


def draw_snapshot(
    fig: Canvas,
    ax: Axes,
    ds: xr.Dataset,
    index: int,
    window: tuple[float, float] | None,
    color_by: str,
) -> EllipseCollection:
    """Grains as true-size disks coloured by force, speed or spin, the intruder filled on top.

    Force and speed use 0 to their 99th percentile (viridis); spin is signed
    (counter-clockwise > 0) on a symmetric diverging scale, +-its 99th percentile of |spin|.
    """
    if "snapshot" not in ds.dims or ds.sizes["snapshot"] == 0:
        raise ValueError("the result holds no snapshots")
    if color_by not in COLOR_BY:
        raise ValueError(f"color_by must be one of {', '.join(COLOR_BY)}, got {color_by!r}")
    snap = ds.isel(snapshot=index)
    x, y = snap["grain_x"].values, snap["grain_y"].values
    r = ds["grain_radius"].values
    ix, iy = float(snap["snapshot_intruder_x"]), float(snap["snapshot_intruder_y"])
    mask, (x0, x1, y0, y1) = _window_mask(x, y, r, ix, iy, window)
    if color_by == "force":
        values, label = snap["grain_force"].values, "contact force (N)"
    elif color_by == "speed":
        values = np.hypot(snap["grain_vx"].values, snap["grain_vy"].values)
        label = "grain speed (m/s)"
    else:
        values, label = snap["grain_spin"].values, "spin (rad/s, ccw > 0)"
    shown = values[mask]
    # a few hard contacts dominate the force range: clip the scale at the 99th percentile
    scale = np.abs(shown) if color_by == "spin" else shown
    vmax = float(np.nanpercentile(scale, 99)) if shown.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    vmin, cmap = (-vmax, "coolwarm") if color_by == "spin" else (0.0, "viridis")
    disks = EllipseCollection(
        2 * CM * r[mask],
        2 * CM * r[mask],
        np.zeros(int(mask.sum())),
        units="xy",
        offsets=CM * np.column_stack([x[mask], y[mask]]),
        offset_transform=ax.transData,
        cmap=cmap,
        norm=Normalize(vmin, vmax),
        linewidths=0,
    )
    disks.set_array(shown)
    ax.add_collection(disks)
    ax.add_patch(outline_patch(ds, ix, iy, facecolor=INTRUDER_COLOR, edgecolor="k", zorder=3))
    for patch in _further_bodies(ds, float(snap["snapshot_time"])):
        ax.add_patch(patch)
    ax.set_xlim(CM * x0, CM * x1)
    ax.set_ylim(CM * y0, CM * y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    ax.set_title(f"t = {float(snap['snapshot_time']):.3g} s", fontsize="medium")
    extend = "both" if color_by == "spin" else "max"
    fig.colorbar(disks, ax=ax, label=label, extend=extend, shrink=0.8)
    return disks


def _mean_profiles(ds: xr.Dataset) -> dict[str, np.ndarray]:
    """Angular profiles averaged over the samples used for time averages."""
    mask = _average_mask(ds)
    return {name: np.nanmean(ds[name].values[mask], axis=0) for name, _, _ in PROFILE_SERIES}


def _profile_axes_style(ax: Axes) -> None:
    ax.set_xlim(-1.0, 1.0)
    ax.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0])
    ax.axvline(0.0, color="0.7", lw=0.5)


def _draw_profile_pair(fig: Canvas, ds: xr.Dataset, spec: SubplotSpec) -> list[Axes]:
    """Forces (drag and lift) and contacts vs phi/pi in two stacked axes of ``spec``."""
    grid = spec.subgridspec(2, 1, hspace=0.08)
    ax_f = fig.add_subplot(grid[0])
    ax_n = fig.add_subplot(grid[1], sharex=ax_f)
    phi = ds["phi"].values / np.pi
    prof = _mean_profiles(ds)
    for name, label, color in PROFILE_SERIES[:2]:
        ax_f.plot(phi, prof[name], "o-", ms=3, color=color, label=label)
    ax_f.axhline(0.0, color="0.5", lw=0.5)
    ax_f.set_ylabel("force per bin (N)")
    ax_f.legend(fontsize="small", frameon=False)
    name, label, color = PROFILE_SERIES[2]
    ax_n.plot(phi, prof[name], "o-", ms=3, color=color)
    ax_n.set_ylabel(label)
    ax_n.set_xlabel(r"$\phi/\pi$")
    for ax in (ax_f, ax_n):
        _profile_axes_style(ax)
    ax_f.tick_params(labelbottom=False)
    return [ax_f, ax_n]


def _draw_snapshot_panel(
    fig: Canvas,
    ds: xr.Dataset,
    index: int,
    window: tuple[float, float] | None,
    color_by: str,
) -> list[Axes]:
    """Snapshot (left, with colour bar) and time-averaged angular profiles (right)."""
    grid = fig.add_gridspec(1, 2, width_ratios=(1.6, 1.0), wspace=0.3)
    ax = fig.add_subplot(grid[0])
    draw_snapshot(fig, ax, ds, index, window, color_by)
    return [ax, *_draw_profile_pair(fig, ds, grid[1])]


def plot_time_series(ds: xr.Dataset) -> Figure:
    """Drag and lift vs intruder travel (cm, like the paper's Fig. 2): the transient excluded
    from averages shaded, the mean as a dashed line with a +-sem band."""
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    _draw_time_series(fig, ds)
    return fig


def plot_snapshot(
    ds: xr.Dataset,
    index: int = -1,
    *,
    window: tuple[float, float] | None = None,
    color_by: str = "force",
) -> Figure:
    """Snapshot ``index`` (grains at true size coloured by contact force or ``"speed"``, the
    intruder filled) beside the time-averaged angular drag, lift and contact profiles.

    ``window = (width, height)`` [m] centred on the intruder; default 30 cm wide (all grains
    when the bed is narrower) and the full bed height.
    """
    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    _draw_snapshot_panel(fig, ds, index, window, color_by)
    fig.suptitle(_title(ds), fontsize="medium")
    return fig


def plot_fields(
    ds: xr.Dataset, *, quantity: str = "number_density", arrows: int = ARROWS_PER_AXIS
) -> Figure:
    """Time-averaged ``number_density`` (or ``area_fraction``) around the intruder with the
    lab-frame mean grain velocity as arrows, intruder outline at the origin (paper Fig. 15).

    Arrows are drawn on every ``k``-th cell, ``k`` chosen so that at most ``arrows`` show
    along each axis (a 60 x 60 field would otherwise be a solid mat of arrows).
    """
    if quantity not in ("number_density", "area_fraction"):
        raise ValueError(f"quantity must be number_density or area_fraction, got {quantity!r}")
    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax = fig.subplots()
    fx, fy = CM * ds["field_x"].values, CM * ds["field_y"].values
    if quantity == "number_density":
        image, label = ds["field_number_density"].values / CM**2, r"grains per cm$^2$"
    else:
        image, label = ds["field_area_fraction"].values, "area fraction"
    mesh = ax.pcolormesh(fx, fy, image, shading="nearest", cmap="Greys")
    fig.colorbar(mesh, ax=ax, label=label)
    ky = max(1, -(-fy.size // max(1, arrows)))  # ceil division
    kx = max(1, -(-fx.size // max(1, arrows)))
    gx, gy = np.meshgrid(fx[::kx], fy[::ky])
    vx = np.ma.masked_invalid(CM * ds["field_vx"].values[::ky, ::kx])
    vy = np.ma.masked_invalid(CM * ds["field_vy"].values[::ky, ::kx])
    ax.quiver(gx, gy, vx, vy, color="C3", angles="xy", pivot="middle")
    ax.add_patch(outline_patch(ds, 0.0, 0.0, facecolor="none", edgecolor="C0", lw=1.5))
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x - x_I$ (cm)")
    ax.set_ylabel(r"$y - y_I$ (cm)")
    samples = ds.attrs.get("field_samples")
    suffix = f" ({int(samples)} samples)" if samples is not None else ""
    ax.set_title(f"{_title(ds)}; velocity in cm/s{suffix}", fontsize="medium")
    return fig


def plot_profiles(ds: xr.Dataset) -> Figure:
    """Time-averaged angular profiles of drag, lift and contacts vs phi/pi (three panels)."""
    fig = Figure(figsize=(6.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    phi = ds["phi"].values / np.pi
    prof = _mean_profiles(ds)
    for ax, (name, label, color) in zip(axes, PROFILE_SERIES, strict=True):
        ax.plot(phi, prof[name], "o-", ms=3, color=color)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_ylabel(label)
        _profile_axes_style(ax)
    axes[-1].set_xlabel(r"$\phi/\pi$")
    axes[0].set_title(_title(ds), fontsize="medium")
    return fig


def demo_figure(ds: xr.Dataset, index: int = -1) -> Figure:
    """One overview figure: snapshot ``index`` coloured by grain speed across the top (the
    flow around the body: grains pushed ahead, thrown over it, the cavity behind it), drag and
    lift time series (bottom left) and the angular profiles (bottom right); without snapshots
    only the bottom row."""
    has_snapshot = "snapshot" in ds.dims and ds.sizes["snapshot"] > 0
    fig = Figure(figsize=(11.0, 8.5) if has_snapshot else (11.0, 4.0), layout="constrained")
    bottom = fig
    if has_snapshot:
        top, bottom = fig.subfigures(2, 1, height_ratios=(1.2, 1.0))  # type: ignore[misc]
        draw_snapshot(top, top.subplots(), ds, index, None, "speed")
    left, right = bottom.subfigures(1, 2, width_ratios=(1.7, 1.0))  # type: ignore[misc]
    _draw_time_series(left, ds)
    _draw_profile_pair(right, ds, right.add_gridspec(1, 1)[0])
    return fig


def save(fig: Figure, stem: str | os.PathLike[str]) -> list[Path]:
    """Write ``<stem>.png`` (150 dpi) and ``<stem>.pdf``; parent folders are created."""
    base = Path(stem)
    base.parent.mkdir(parents=True, exist_ok=True)
    paths = [base.with_name(base.name + ".png"), base.with_name(base.name + ".pdf")]
    fig.savefig(paths[0], dpi=PNG_DPI)
    fig.savefig(paths[1])
    return paths
