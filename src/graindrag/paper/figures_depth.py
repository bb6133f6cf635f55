"""The paper's figures against depth: Figs. 6, 7, 11, 12 and 21-25."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..plotting import CM
from ..study.fits import fit_drag_depth
from .figure_base import (
    DEPTH_MARKERS,
    Context,
    Skip,
    _depth_label,
    _enough,
    _errorbar,
    _new,
    _panel,
    _profiles,
    _series,
    _zero_line,
)

__all__ = ["fig06", "fig07", "fig11", "fig12", "fig21", "fig22", "fig23", "fig24", "fig25"]


def _vs_depth(
    ctx: Context,
    ax: Axes,
    shapes: Sequence[str],
    var: str,
    targets: Sequence[float],
    fit: xr.Dataset | None,
) -> None:
    """``var`` vs D, one series per (shape, speed); half-circle solid, inverted open."""
    speeds = ctx.pick("speed", targets, "V")
    markers = ("o", "s", "^") if len(shapes) == 1 else ("^", ">")
    drawn = 0
    for si, shape in enumerate(shapes):
        filled = si == 0  # one shape: solid; half-circle solid, inverted open
        for k, v in enumerate(speeds):
            d, y, e = _series(ctx.avg, var, shape=shape, speed=v)
            if not _enough(y, 2):
                continue
            label = f"{shape.replace('_', ' ')}, {ctx.speed_label(v)}"
            color = f"C{k}"
            _errorbar(
                ax,
                d * CM,
                y,
                e,
                marker=markers[k % len(markers)],
                filled=filled,
                color=color,
                label=label,
            )
            drawn += 1
            if fit is not None:
                c, ee = (float(fit[p].sel(shape=shape, speed=v)) for p in ("c", "e"))
                if math.isfinite(c) and math.isfinite(ee):
                    dd = np.linspace(float(np.nanmin(d)), float(np.nanmax(d)), 50)
                    ax.plot(
                        dd * CM,
                        c + ee * dd,
                        color=color,
                        lw=1.0,
                        gid="fit",
                        ls="-" if filled else "--",
                    )
    if drawn == 0:
        raise Skip("no speed has two depths")
    if var.startswith("lift"):
        _zero_line(ax)
    ax.set_xlabel(r"$D$ (cm)")
    ax.legend(fontsize="small", frameon=False)


def fig06(ctx: Context) -> Figure:
    """Drag on the circle vs D for three speeds, linear fits."""
    ctx.need("depth", 2, "depths")
    shapes = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _vs_depth(ctx, ax, shapes, "drag", (0.618, 1.65, 2.47), fit_drag_depth(ctx.avg))
    ax.set_ylabel(r"$\langle R\rangle$ (N)")
    return fig


def fig07(ctx: Context) -> Figure:
    """Drag on the half-circle (solid) and inverted (open) vs D, two speeds, linear fits."""
    ctx.need("depth", 2, "depths")
    shapes = ctx.shapes(["half_circle", "inverted_half_circle"])
    fig, (ax,) = _new()
    _vs_depth(ctx, ax, shapes, "drag", (0.617, 2.47), fit_drag_depth(ctx.avg))
    ax.set_ylabel(r"$\langle R\rangle$ (N)")
    return fig


def fig11(ctx: Context) -> Figure:
    """Lift on the circle vs D for three speeds."""
    ctx.need("depth", 2, "depths")
    shapes = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _vs_depth(ctx, ax, shapes, "lift", (0.618, 1.65, 2.47), None)
    ax.set_ylabel(r"$\langle L\rangle$ (N)")
    return fig


def fig12(ctx: Context) -> Figure:
    """Lift on the half-circle (solid) and inverted (open) vs D, two speeds."""
    ctx.need("depth", 2, "depths")
    shapes = ctx.shapes(["half_circle", "inverted_half_circle"])
    fig, (ax,) = _new()
    _vs_depth(ctx, ax, shapes, "lift", (0.618, 2.47), None)
    ax.set_ylabel(r"$\langle L\rangle$ (N)")
    return fig


def _top_bottom_vs_depth(
    ctx: Context, ax: Axes, shape: str, kind: str, targets: Sequence[float]
) -> None:
    """Top (open) and bottom (solid) ``kind`` vs D, lines as guides to the eye."""
    speeds = ctx.pick("speed", targets, "V")
    drawn = 0
    for k, v in enumerate(speeds):
        for part, filled in (("top", False), ("bottom", True)):
            d, y, e = _series(ctx.avg, f"{kind}_{part}", shape=shape, speed=v)
            if not _enough(y, 2):
                continue
            _errorbar(
                ax,
                d * CM,
                y,
                e,
                marker=DEPTH_MARKERS[k],
                filled=filled,
                color=f"C{k}",
                label=f"{part}, {ctx.speed_label(v)}",
                ls="-",
            )
            drawn += 1
    if drawn == 0:
        raise Skip(f"no speed of {shape} has two depths")
    if kind == "lift":
        _zero_line(ax)
    ax.set_xlabel(r"$D$ (cm)")
    ax.set_ylabel(r"$\langle L\rangle$ (N)" if kind == "lift" else r"$\langle N\rangle$")
    ax.legend(fontsize="x-small", frameon=False, ncol=2)


def fig23(ctx: Context) -> Figure:
    """Top/bottom lift on the circle vs D for three speeds."""
    ctx.need("depth", 2, "depths")
    (shape,) = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _top_bottom_vs_depth(ctx, ax, shape, "lift", (0.618, 1.65, 2.47))
    return fig


def fig24(ctx: Context) -> Figure:
    """Top/bottom contact numbers of the circle vs D for three speeds."""
    ctx.need("depth", 2, "depths")
    (shape,) = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _top_bottom_vs_depth(ctx, ax, shape, "contacts", (0.618, 1.65, 2.47))
    return fig


def fig25(ctx: Context) -> Figure:
    """Top/bottom lift vs D, two speeds: (a) half-circle, (b) inverted half-circle."""
    ctx.need("depth", 2, "depths")
    shapes = ctx.shapes(["half_circle", "inverted_half_circle"])
    fig, axes = _new(len(shapes), ncols=len(shapes))
    for ax, shape, letter in zip(axes, shapes, "ab", strict=False):
        _top_bottom_vs_depth(ctx, ax, shape, "lift", (0.618, 2.47))
        ax.set_title(shape.replace("_", " "), fontsize="medium")
        _panel(ax, letter)
    return fig


PROFILE_DEPTHS = (0.0375, 0.075, 0.1125, 0.1875, 0.22, 0.2575, 0.295, 0.3325)


def _profiles_vs_depth(ctx: Context, ax: Axes, var: str, speed: float) -> int:
    depths = ctx.pick("depth", PROFILE_DEPTHS, "D")
    return _profiles(
        ctx, ax, var, {"shape": "circle", "speed": speed}, "depth", depths, _depth_label
    )


def fig21(ctx: Context) -> Figure:
    """Lift profiles on the circle at V = 247 cm/s for eight depths."""
    ctx.need("depth", 2, "depths")
    ctx.shapes(["circle"])
    (speed,) = ctx.pick("speed", (2.47,), "V")
    fig, (ax,) = _new()
    if _profiles_vs_depth(ctx, ax, "profile_lift", speed) == 0:
        raise Skip(f"no profiles at {ctx.speed_label(speed)}")
    _zero_line(ax)
    ax.set_ylabel(r"$\langle L(\phi)\rangle$ (N)")
    ax.set_title(f"circle, {ctx.speed_label(speed)}", fontsize="medium")
    ax.legend(fontsize="x-small", frameon=False, ncol=2)
    return fig


def fig22(ctx: Context) -> Figure:
    """Contact profiles of the circle at V = 247 cm/s; inset at 168 cm/s when present."""
    ctx.need("depth", 2, "depths")
    ctx.shapes(["circle"])
    (speed,) = ctx.pick("speed", (2.47,), "V")
    fig, (ax,) = _new()
    if _profiles_vs_depth(ctx, ax, "profile_contacts", speed) == 0:
        raise Skip(f"no profiles at {ctx.speed_label(speed)}")
    ax.set_ylabel(r"$\langle N(\phi)\rangle$")
    ax.set_title(f"circle, {ctx.speed_label(speed)}", fontsize="medium")
    ax.legend(fontsize="x-small", frameon=False, loc="center left")
    speeds = ctx.avg["speed"].values
    others = speeds[speeds != speed]
    if others.size:
        inset_speed = float(others[np.argmin(np.abs(others - 1.68))])
        inset = ax.inset_axes((0.62, 0.55, 0.36, 0.42))
        _profiles_vs_depth(ctx, inset, "profile_contacts", inset_speed)
        inset.set_title(ctx.speed_label(inset_speed), fontsize="x-small")
        inset.tick_params(labelsize="x-small")
        inset.set_xlabel("")
    return fig
