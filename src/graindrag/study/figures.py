"""The paper's Figs. 2-25 from a study directory, named ``figNN`` (PNG and PDF).

Each figure takes the parameters its caption names (e.g. Fig. 13: the circle at D = 15 cm and
eight speeds); where the study has other values, the nearest ones present are used and the
substitution is reported (a quick or a custom study still gets every figure its data
supports), and the legends give the values actually drawn. A figure whose data the study
lacks (a shape not run, a single depth for a figure against depth, no fields) is skipped
with the reason. Error bars are the standard errors over seeds, floored by the runs' own
time-averaging errors (``X_err`` of :func:`~.analysis.average`);
fits are those of :mod:`graindrag.study.analysis`. ``vs="fr"`` puts the Froude number
Fr = V^2/(g d_I) on the speed axes (log scale: it spans four decades).

For counting in tests and scripts: data series with error bars are the axes'
``ErrorbarContainer``\\ s; other lines carry a ``gid``: ``"series"`` (data without error
bars: time series, profiles), ``"fit"`` (fits) or ``"reference"`` (zero lines).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..plotting import CM, INTRUDER_COLOR, draw_snapshot, outline_patch, save
from .analysis import average, fit_drag_depth, fit_drag_speed, fit_lift_speed, load_study

__all__ = ["FIGURES", "Context", "FigureResult", "Skip", "draw_all", "draw_figure"]

DEPTH_MARKERS = ("o", "s", "^", "D", "v", "<", ">", "p", "h", "*")
PROFILE_STYLES: tuple[dict[str, Any], ...] = (
    {"ls": "-"},
    {"ls": ":"},
    {"ls": "--"},
    {"ls": "-."},
    {"ls": "-", "marker": "o"},
    {"ls": "-", "marker": "s"},
    {"ls": "-", "marker": "*"},
    {"ls": "-", "marker": "x"},
)
LINE_STYLES = ("-", ":", "--", "-.")
#: A substitution is reported when the value used differs from the caption's by more.
NOTE_TOLERANCE = 0.02


class Skip(Exception):  # noqa: N818 - a control-flow signal, not an error
    """The study lacks the data a figure needs; the message says what."""


@dataclass
class FigureResult:
    """One figure: the files written, or why it was skipped; substitutions made."""

    name: str
    paths: list[Path] = field(default_factory=list)
    skipped: str | None = None
    notes: list[str] = field(default_factory=list)
    figure: Figure | None = None


@dataclass
class Context:
    """What every figure builder reads: the combined and averaged study, the x-axis choice;
    ``runs_used`` collects the run files the figures read (the compact record keeps them)."""

    ds: xr.Dataset
    avg: xr.Dataset
    vs: str
    notes: list[str] = field(default_factory=list)
    runs_used: list[str] = field(default_factory=list)

    # ---------------------------------------------------------------- selection
    def shapes(self, wanted: Sequence[str]) -> list[str]:
        present = [s for s in wanted if s in self.avg["shape"].values and self._has(shape=s)]
        if not present:
            raise Skip(f"no runs of shape {' or '.join(wanted)}")
        return present

    def _has(self, **sel: Any) -> bool:
        return bool(np.isfinite(self.avg["drag"].sel(**sel).values).any())

    def pick(self, dim: str, targets: Sequence[float], label: str) -> list[float]:
        """The values of ``dim`` to draw for the caption's ``targets``.

        All values present when there are no more of them than targets (sorted); otherwise,
        target by target, the nearest value not yet taken (caption order). A note records
        the values used where they differ from the caption's.
        """
        values = [float(v) for v in self.avg[dim].values]
        if len(values) <= len(targets):
            chosen = sorted(values)
        else:
            chosen = []
            for t in targets:
                free = [v for v in values if v not in chosen]
                chosen.append(free[int(np.argmin([abs(v - t) for v in free]))])
        off = len(chosen) != len(targets) or any(
            abs(v - t) > NOTE_TOLERANCE * t for v, t in zip(chosen, targets, strict=False)
        )
        if off:
            unit = "cm/s" if dim == "speed" else "cm"
            used = ", ".join(f"{CM * v:.4g}" for v in chosen)
            paper = ", ".join(f"{CM * t:.4g}" for t in targets)
            self.notes.append(f"{label} = {used} {unit} for the paper's {paper}")
        return chosen

    def need(self, dim: str, n: int, what: str) -> None:
        if self.avg.sizes[dim] < n:
            raise Skip(f"needs at least {n} {what}; the study has {self.avg.sizes[dim]}")

    # ---------------------------------------------------------------- axes
    def speed_x(self, speeds: np.ndarray) -> np.ndarray:
        speeds = np.asarray(speeds, dtype=float)
        if self.vs == "fr":
            return speeds**2 / (self.avg.attrs["gravity"] * self.avg.attrs["d_intruder"])
        return speeds * CM

    def speed_axis(self, ax: Axes) -> None:
        if self.vs == "fr":
            ax.set_xscale("log")
            ax.set_xlabel(r"Fr $= V^2/(g d_I)$")
        else:
            ax.set_xlabel(r"$V$ (cm/s)")

    def speed_label(self, v: float) -> str:
        if self.vs == "fr":
            fr = v**2 / (self.avg.attrs["gravity"] * self.avg.attrs["d_intruder"])
            return f"Fr = {fr:.3g}"
        return f"V = {v * CM:.3g} cm/s"


def _depth_label(d: float) -> str:
    return f"D = {d * CM:.3g} cm"


def _errorbar(
    ax: Axes, x, y, yerr, *, marker: str, filled: bool, color: str, label: str, ls: str = "none"
):
    """One data series with error bars, solid or open symbols like the paper's."""
    yerr = np.where(np.isfinite(yerr), yerr, 0.0)
    return ax.errorbar(
        x,
        y,
        yerr=yerr,
        marker=marker,
        ls=ls,
        color=color,
        capsize=2,
        ms=5,
        mfc=color if filled else "white",
        mec=color,
        label=label,
    )


def _series(avg: xr.Dataset, var: str, **sel: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(coordinate, mean, sem) of ``var`` along the one dim left after ``sel``."""
    da = avg[var].sel(**sel)
    sem = avg[f"{var}_err" if f"{var}_err" in avg else f"{var}_sem"].sel(**sel)
    (dim,) = da.dims
    return da[dim].values, da.values, sem.values


def _enough(y: np.ndarray, n: int = 1) -> bool:
    return int(np.isfinite(y).sum()) >= n


def _zero_line(ax: Axes) -> None:
    ax.axhline(0.0, color="0.6", lw=0.6, gid="reference")


def _panel(ax: Axes, letter: str) -> None:
    ax.text(0.02, 0.95, f"({letter})", transform=ax.transAxes, va="top", fontweight="bold")


def _new(
    n_axes: int = 1, *, ncols: int = 1, size: tuple[float, float] = (6.0, 4.5)
) -> tuple[Figure, list[Axes]]:
    nrows = math.ceil(n_axes / ncols)
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel().tolist()
    for ax in axes[n_axes:]:
        ax.remove()
    return fig, axes[:n_axes]


# --------------------------------------------------------------------------- vs speed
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


# --------------------------------------------------------------------------- vs depth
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


# --------------------------------------------------------------------------- profiles
def _profiles(
    ctx: Context,
    ax: Axes,
    var: str,
    sel: dict,
    dim: str,
    values: Sequence[float],
    label: Callable[[float], str],
) -> int:
    """Seed-averaged angular profiles of ``var`` at ``sel``, one line per value of ``dim``."""
    if var not in ctx.avg:
        raise Skip("the study has no angular profiles")
    phi = ctx.avg["phi"].values / np.pi
    drawn = 0
    for k, v in enumerate(values):
        prof = ctx.avg[var].sel({**sel, dim: v}).values
        if not np.isfinite(prof).any():
            continue
        style = PROFILE_STYLES[k % len(PROFILE_STYLES)]
        ax.plot(
            phi,
            prof,
            color="k" if k < 4 else f"C{k - 4}",
            ms=4,
            lw=1.0,
            gid="series",
            label=label(v),
            **style,
        )
        drawn += 1
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel(r"$\phi/\pi$")
    return drawn


PROFILE_SPEEDS = (0.102, 0.412, 0.824, 1.24, 1.65, 2.27, 2.68, 3.09)
PROFILE_DEPTHS = (0.0375, 0.075, 0.1125, 0.1875, 0.22, 0.2575, 0.295, 0.3325)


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


# --------------------------------------------------------------------------- fields, runs
def _open_run(ctx: Context, path: str) -> xr.Dataset | None:
    """A run's result file, or in a compact record the extract of it kept there (None when
    the record kept none)."""
    from .record import open_run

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


FIGURES: dict[str, Callable[[Context], Figure]] = {
    f"fig{n:02d}": f
    for n, f in sorted(
        {
            2: fig02,
            3: fig03,
            4: fig04,
            5: fig05,
            6: fig06,
            7: fig07,
            8: fig08,
            9: fig09,
            10: fig10,
            11: fig11,
            12: fig12,
            13: fig13,
            14: fig14,
            15: fig15,
            16: fig16,
            17: fig17,
            18: fig18,
            19: fig19,
            20: fig20,
            21: fig21,
            22: fig22,
            23: fig23,
            24: fig24,
            25: fig25,
        }.items()
    )
}


def draw_figure(name: str, ctx: Context) -> FigureResult:
    """Build one figure (not saved); ``skipped`` says why when the data are lacking."""
    ctx.notes = []
    result = FigureResult(name)
    try:
        result.figure = FIGURES[name](ctx)
    except Skip as why:
        result.skipped = str(why)
    result.notes = list(dict.fromkeys(ctx.notes))
    return result


def draw_all(
    study_dir: str | Path,
    *,
    vs: str = "v",
    only: Sequence[str] | None = None,
    out: str | Path | None = None,
    keep: bool = False,
    data: xr.Dataset | None = None,
) -> list[FigureResult]:
    """Draw every figure the study supports into ``out`` (default ``STUDY_DIR/figures``).

    ``vs`` is ``"v"`` (speed in cm/s) or ``"fr"`` (Froude number); ``only`` names a subset
    (``["fig03", "fig17"]``); ``keep`` keeps the Figure objects in the results (for tests);
    ``data`` is the study's :func:`~.analysis.combine` dataset when already at hand;
    ``study_dir`` may be a compact record (:mod:`graindrag.study.record`).
    """
    if vs not in ("v", "fr"):
        raise ValueError(f"vs must be 'v' or 'fr', got {vs!r}")
    names = list(FIGURES) if only is None else list(only)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figures {unknown}; choose from fig02 ... fig25")
    ds, avg = (data, average(data)) if data is not None else load_study(study_dir, fields=True)
    ctx = Context(ds=ds, avg=avg, vs=vs)
    target = Path(out) if out is not None else Path(study_dir) / "figures"
    suffix = "" if vs == "v" else "_fr"
    results = []
    for name in names:
        res = draw_figure(name, ctx)
        if res.figure is not None:
            res.paths = save(res.figure, target / f"{name}{suffix}")
            if not keep:
                res.figure = None
        results.append(res)
    return results
