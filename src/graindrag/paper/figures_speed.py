"""The paper's figures against speed: Figs. 3-5, 8-10, 13, 14, 17, 18 and 20."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..study.fits import fit_drag_speed, fit_lift_speed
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

__all__ = [
    "fig03",
    "fig04",
    "fig05",
    "fig08",
    "fig09",
    "fig10",
    "fig13",
    "fig14",
    "fig17",
    "fig18",
    "fig20",
]


def _fit_curve_speed(
    ctx: Context,
    ax: Axes,
    fit: xr.Dataset,
    sel: dict,
    ls: str,
    color: str,
    speeds: np.ndarray,
    label: str,
) -> None:
    """Draw ``a + b V^2`` from a fit dataset at ``sel`` over the span of ``speeds``."""
    a, b = (float(fit[k].sel(**sel)) for k in ("a", "b"))
    if not (math.isfinite(a) and math.isfinite(b)):
        return
    ea, eb = (float(fit[f"{k}_err"].sel(**sel)) for k in ("a", "b"))
    v = np.linspace(float(np.nanmin(speeds)), float(np.nanmax(speeds)), 200)
    text = f"{label}: {a:.3g}±{ea:.2g} + ({b:.3g}±{eb:.2g}) V²"
    ax.plot(ctx.speed_x(v), a + b * v**2, ls=ls, color=color, lw=1.2, gid="fit", label=text)


def _vs_speed(
    ctx: Context,
    shape: str,
    var: str,
    ylabel: str,
    fit: xr.Dataset | None = None,
) -> Figure:
    """``var`` of ``shape`` against V for the caption's three depths (Figs. 3-5, 8-10)."""
    ctx.need("speed", 2, "speeds")
    (shape,) = ctx.shapes([shape])
    depths = ctx.pick("depth", (0.0375, 0.075, 0.15), "D")
    fig, (axes,) = _new()
    drawn = 0
    for k, d in enumerate(depths):
        v, y, e = _series(ctx.avg, var, shape=shape, depth=d)
        if not _enough(y, 2):
            continue
        _errorbar(
            axes,
            ctx.speed_x(v),
            y,
            e,
            marker=DEPTH_MARKERS[k],
            filled=True,
            color=f"C{k}",
            label=_depth_label(d),
        )
        drawn += 1
    if drawn == 0:
        raise Skip(f"no depth of {shape} has two speeds")
    if fit is not None:
        v = ctx.avg["speed"].values
        _fit_curve_speed(
            ctx,
            axes,
            fit,
            {"shape": shape, "depth": depths[0]},
            "--",
            "k",
            v,
            f"fit {_depth_label(depths[0])}",
        )
    if var.startswith("lift"):
        _zero_line(axes)
    ctx.speed_axis(axes)
    axes.set_ylabel(ylabel)
    axes.set_title(shape.replace("_", " "), fontsize="medium")
    axes.legend(fontsize="small", frameon=False)
    return fig


def fig03(ctx: Context) -> Figure:
    """Drag on the circle vs V for three depths, quadratic fit to the shallowest."""
    return _vs_speed(ctx, "circle", "drag", r"$\langle R\rangle$ (N)", fit_drag_speed(ctx.avg))


def fig04(ctx: Context) -> Figure:
    """Drag on the half-circle vs V."""
    return _vs_speed(ctx, "half_circle", "drag", r"$\langle R\rangle$ (N)", fit_drag_speed(ctx.avg))


def fig05(ctx: Context) -> Figure:
    """Drag on the inverted half-circle vs V."""
    return _vs_speed(
        ctx, "inverted_half_circle", "drag", r"$\langle R\rangle$ (N)", fit_drag_speed(ctx.avg)
    )


def fig08(ctx: Context) -> Figure:
    """Lift on the circle vs V for three depths."""
    return _vs_speed(ctx, "circle", "lift", r"$\langle L\rangle$ (N)")


def fig09(ctx: Context) -> Figure:
    """Lift on the half-circle vs V."""
    return _vs_speed(ctx, "half_circle", "lift", r"$\langle L\rangle$ (N)")


def fig10(ctx: Context) -> Figure:
    """Lift on the inverted half-circle vs V."""
    return _vs_speed(ctx, "inverted_half_circle", "lift", r"$\langle L\rangle$ (N)")


def _top_bottom_vs_speed(ctx: Context, ax: Axes, shape: str, kind: str, fits: bool = False) -> None:
    """Top (open) and bottom (solid) ``kind`` (lift, contacts) vs V for three depths."""
    depths = ctx.pick("depth", (0.0375, 0.075, 0.15), "D")
    drawn = 0
    ls = "-" if kind == "contacts" else "none"  # contacts: lines as guides to the eye
    for k, d in enumerate(depths):
        for part, filled in (("top", False), ("bottom", True)):
            v, y, e = _series(ctx.avg, f"{kind}_{part}", shape=shape, depth=d)
            if not _enough(y, 2):
                continue
            _errorbar(
                ax,
                ctx.speed_x(v),
                y,
                e,
                marker=DEPTH_MARKERS[k],
                filled=filled,
                color=f"C{k}",
                label=f"{part}, {_depth_label(d)}",
                ls=ls,
            )
            drawn += 1
    if drawn == 0:
        raise Skip(f"no depth of {shape} has two speeds")
    if fits:
        v = ctx.avg["speed"].values
        _fit_curve_speed(
            ctx,
            ax,
            fit_lift_speed(ctx.avg, "top"),
            {"shape": shape, "depth": depths[0]},
            "--",
            "k",
            v,
            f"top fit {_depth_label(depths[0])}",
        )
        _fit_curve_speed(
            ctx,
            ax,
            fit_lift_speed(ctx.avg, "bottom"),
            {"shape": shape, "depth": depths[-1]},
            "-",
            "k",
            v,
            f"bottom fit {_depth_label(depths[-1])}",
        )
    if kind == "lift":
        _zero_line(ax)
    ctx.speed_axis(ax)
    ax.set_ylabel(r"$\langle L\rangle$ (N)" if kind == "lift" else r"$\langle N\rangle$")
    ax.legend(fontsize="x-small", frameon=False, ncol=2)


def fig17(ctx: Context) -> Figure:
    """Top/bottom lift on the circle vs V; quadratic fits (top: shallowest, bottom: deepest)."""
    ctx.need("speed", 2, "speeds")
    (shape,) = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _top_bottom_vs_speed(ctx, ax, shape, "lift", fits=True)
    return fig


def fig18(ctx: Context) -> Figure:
    """Top/bottom contact numbers of the circle vs V."""
    ctx.need("speed", 2, "speeds")
    (shape,) = ctx.shapes(["circle"])
    fig, (ax,) = _new()
    _top_bottom_vs_speed(ctx, ax, shape, "contacts")
    return fig


def fig20(ctx: Context) -> Figure:
    """Top/bottom lift vs V: (a) half-circle, (b) inverted half-circle."""
    ctx.need("speed", 2, "speeds")
    shapes = ctx.shapes(["half_circle", "inverted_half_circle"])
    fig, axes = _new(len(shapes), ncols=len(shapes))
    for ax, shape, letter in zip(axes, shapes, "ab", strict=False):
        _top_bottom_vs_speed(ctx, ax, shape, "lift")
        ax.set_title(shape.replace("_", " "), fontsize="medium")
        _panel(ax, letter)
    return fig


PROFILE_SPEEDS = (0.102, 0.412, 0.824, 1.24, 1.65, 2.27, 2.68, 3.09)


def _profiles_vs_speed(ctx: Context, var: str, ylabel: str) -> Figure:
    ctx.need("speed", 2, "speeds")
    (shape,) = ctx.shapes(["circle"])
    (depth,) = ctx.pick("depth", (0.15,), "D")
    speeds = ctx.pick("speed", PROFILE_SPEEDS, "V")
    fig, (ax,) = _new()
    if (
        _profiles(ctx, ax, var, {"shape": shape, "depth": depth}, "speed", speeds, ctx.speed_label)
        == 0
    ):
        raise Skip(f"no profiles at {_depth_label(depth)}")
    if var == "profile_lift":
        _zero_line(ax)
    ax.set_ylabel(ylabel)
    ax.set_title(f"circle, {_depth_label(depth)}", fontsize="medium")
    ax.legend(fontsize="x-small", frameon=False, ncol=2)
    return fig


def fig13(ctx: Context) -> Figure:
    """Lift profiles on the circle at D = 15 cm for eight speeds."""
    return _profiles_vs_speed(ctx, "profile_lift", r"$\langle L(\phi)\rangle$ (N)")


def fig14(ctx: Context) -> Figure:
    """Contact number profiles of the circle at D = 15 cm for eight speeds."""
    return _profiles_vs_speed(ctx, "profile_contacts", r"$\langle N(\phi)\rangle$")
