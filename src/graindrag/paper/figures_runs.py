"""The paper's figures of single runs and fields: Figs. 2, 15, 16 and 19."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..plotting import CM, INTRUDER_COLOR, draw_snapshot, outline_patch
from .figure_base import (
    LINE_STYLES,
    Context,
    Skip,
    _depth_label,
    _new,
    _panel,
    _zero_line,
)

__all__ = ["fig02", "fig15", "fig16", "fig19"]


def _open_run(ctx: Context, path: str) -> xr.Dataset | None:
    """A run's result file, or in a compact record the extract of it kept there (None when
    the record kept none)."""
    from ..study.record import open_run

    return open_run(path, ctx.ds.attrs.get("compact_record"))


def _run_dataset(ctx: Context, shape: str, speed: float, depth: float) -> xr.Dataset:
    """The result file of the first seed present at (shape, speed, depth), fully loaded."""
    files = ctx.ds["run_file"].sel(shape=shape, speed=speed, depth=depth).values
    for path in files:
        if path:
            run = _open_run(ctx, str(path))
            if run is None:
                raise Skip(f"the compact record keeps no extract of {Path(path).name}")
            ctx.runs_used.append(str(path))
            return run
    raise Skip(f"no run of {shape} at {ctx.speed_label(speed)}, {_depth_label(depth)}")


def fig02(ctx: Context) -> Figure:
    """Drag (a) and lift (b) vs displacement at D = 3.75 cm for four speeds (one run each)."""
    (shape,) = ctx.shapes(["circle"])
    (depth,) = ctx.pick("depth", (0.0375,), "D")
    speeds = ctx.pick("speed", (0.103, 1.03, 2.06, 3.09), "V")
    fig, axes = _new(2, size=(6.5, 3.5))
    drawn = 0
    for k, v in enumerate(speeds):
        try:
            run = _run_dataset(ctx, shape, v, depth)
        except Skip:
            continue
        x = run["displacement"].values * CM
        for ax, var in zip(axes, ("drag", "lift"), strict=True):
            ax.plot(
                x,
                run[var].values,
                ls=LINE_STYLES[k % 4],
                color="k",
                lw=0.8,
                gid="series",
                label=ctx.speed_label(v),
            )
        drawn += 1
    if drawn == 0:
        raise Skip(f"no circle run at {_depth_label(depth)}")
    axes[0].set_ylabel(r"$R$ (N)")
    axes[1].set_ylabel(r"$L$ (N)")
    _zero_line(axes[1])
    for ax, letter in zip(axes, "ab", strict=True):
        ax.set_xlabel("displacement (cm)")
        _panel(ax, letter)
    axes[0].legend(fontsize="small", frameon=False)
    axes[0].set_title(f"circle, {_depth_label(depth)}", fontsize="medium")
    return fig


def fig15(ctx: Context) -> Figure:
    """Velocity field in the intruder's frame around the circle (V = 268 cm/s, D = 15 cm)."""
    if "field_vx" not in ctx.avg:
        raise Skip("the study has no flow fields")
    (shape,) = ctx.shapes(["circle"])
    (speed,) = ctx.pick("speed", (2.68,), "V")
    (depth,) = ctx.pick("depth", (0.15,), "D")
    sel = {"shape": shape, "speed": speed, "depth": depth}
    rho = ctx.avg["field_number_density"].sel(sel).values
    if not np.isfinite(rho).any():
        raise Skip(f"no fields at {ctx.speed_label(speed)}, {_depth_label(depth)}")
    fx, fy = CM * ctx.avg["field_x"].values, CM * ctx.avg["field_y"].values
    vx = ctx.avg["field_vx"].sel(sel).values - speed  # lab -> intruder frame
    vy = ctx.avg["field_vy"].sel(sel).values
    fig, (ax,) = _new(size=(6.5, 5.5))
    mesh = ax.pcolormesh(fx, fy, rho / CM**2, shading="nearest", cmap="Greys")
    fig.colorbar(mesh, ax=ax, label=r"grains per cm$^2$")
    k = max(1, math.ceil(fx.size / 24))
    gx, gy = np.meshgrid(fx[::k], fy[::k])
    ax.quiver(
        gx,
        gy,
        np.ma.masked_invalid(CM * vx[::k, ::k]),
        np.ma.masked_invalid(CM * vy[::k, ::k]),
        color="C3",
        angles="xy",
        pivot="middle",
    )
    run = _run_dataset(ctx, shape, speed, depth)
    ax.add_patch(outline_patch(run, 0.0, 0.0, facecolor=INTRUDER_COLOR, edgecolor="k"))
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x - x_I$ (cm)")
    ax.set_ylabel(r"$y - y_I$ (cm)")
    ax.set_title(
        f"circle, {ctx.speed_label(speed)}, {_depth_label(depth)}; intruder frame",
        fontsize="medium",
    )
    return fig


def _snapshot(ctx: Context, fig: Figure, ax: Axes, shape: str, speed: float, depth: float) -> None:
    run = _run_dataset(ctx, shape, speed, depth)
    if "snapshot" not in run.dims or run.sizes["snapshot"] == 0:
        raise Skip("the runs hold no snapshots (measure.snapshots = 0)")
    draw_snapshot(fig, ax, run, -1, None, "force")
    ax.set_title(f"{ctx.speed_label(speed)}, {_depth_label(depth)}", fontsize="medium")


def fig16(ctx: Context) -> Figure:
    """Packing around the circle at V = 247 cm/s, D = 15 cm (last snapshot of one run)."""
    (shape,) = ctx.shapes(["circle"])
    (speed,) = ctx.pick("speed", (2.47,), "V")
    (depth,) = ctx.pick("depth", (0.15,), "D")
    fig, (ax,) = _new(size=(8.0, 5.0))
    _snapshot(ctx, fig, ax, shape, speed, depth)
    return fig


def fig19(ctx: Context) -> Figure:
    """Snapshots at D = 3.75 cm for four speeds, panels (a)-(d)."""
    (shape,) = ctx.shapes(["circle"])
    (depth,) = ctx.pick("depth", (0.0375,), "D")
    speeds = ctx.pick("speed", (0.103, 0.618, 1.03, 1.65), "V")
    fig, axes = _new(len(speeds), ncols=min(2, len(speeds)), size=(5.5, 5.0))
    for ax, v, letter in zip(axes, speeds, "abcd", strict=False):
        _snapshot(ctx, fig, ax, shape, v, depth)
        _panel(ax, letter)
    return fig
