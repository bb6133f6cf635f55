"""What the paper's figures share: the :class:`Context` they read, the :class:`Skip` signal,
styles and drawing helpers (:mod:`graindrag.paper.figures` draws them).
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

from ..plotting import CM

__all__ = ["Context", "FigureResult", "Skip"]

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
