"""Deprecated alias of :mod:`graindrag.paper.figures` (the paper's Figs. 2-25), kept
importable for one release: import from there instead."""

from __future__ import annotations

from ..paper.figure_base import Context, FigureResult, Skip
from ..paper.figures import FIGURES, RUN_FIGURES, draw_all, draw_figure, runs_read
from ..paper.figures_depth import fig06, fig07, fig11, fig12, fig21, fig22, fig23, fig24, fig25
from ..paper.figures_runs import fig02, fig15, fig16, fig19
from ..paper.figures_speed import (
    fig03,
    fig04,
    fig05,
    fig08,
    fig09,
    fig10,
    fig13,
    fig14,
    fig17,
    fig18,
    fig20,
)

__all__ = [
    "FIGURES",
    "RUN_FIGURES",
    "Context",
    "FigureResult",
    "Skip",
    "draw_all",
    "draw_figure",
    "runs_read",
    "fig02",
    "fig03",
    "fig04",
    "fig05",
    "fig06",
    "fig07",
    "fig08",
    "fig09",
    "fig10",
    "fig11",
    "fig12",
    "fig13",
    "fig14",
    "fig15",
    "fig16",
    "fig17",
    "fig18",
    "fig19",
    "fig20",
    "fig21",
    "fig22",
    "fig23",
    "fig24",
    "fig25",
]
