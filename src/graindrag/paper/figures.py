"""The paper's Figs. 2-25 from a study directory, named ``figNN`` (PNG and PDF).

Each figure takes the parameters its caption names (e.g. Fig. 13: the circle at D = 15 cm and
eight speeds); where the study has other values, the nearest ones present are used and the
substitution is reported (a quick or a custom study still gets every figure its data
supports), and the legends give the values actually drawn. A figure whose data the study
lacks (a shape not run, a single depth for a figure against depth, no fields) is skipped
with the reason. Error bars are the standard errors over seeds, floored by the runs' own
time-averaging errors (``X_err`` of :func:`graindrag.study.seeds.average`);
fits are those of :mod:`graindrag.study.fits`. ``vs="fr"`` puts the Froude number
Fr = V^2/(g d_I) on the speed axes (log scale: it spans four decades).

For counting in tests and scripts: data series with error bars are the axes'
``ErrorbarContainer``\\ s; other lines carry a ``gid``: ``"series"`` (data without error
bars: time series, profiles), ``"fit"`` (fits) or ``"reference"`` (zero lines).

The figures live by kind in :mod:`~.figures_speed`, :mod:`~.figures_depth` and
:mod:`~.figures_runs`; :data:`FIGURES` names them all, :func:`draw_all` draws them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure

from ..plotting import save
from ..study.report import load_study
from ..study.seeds import average
from .figure_base import (
    Context,
    FigureResult,
    Skip,
)
from .figures_depth import fig06, fig07, fig11, fig12, fig21, fig22, fig23, fig24, fig25
from .figures_runs import fig02, fig15, fig16, fig19
from .figures_speed import (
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
]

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
    ``data`` is the study's :func:`~graindrag.study.combine.combine` dataset when already at
    hand;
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


#: Figures that draw single runs: a compact record keeps the runs they read (:func:`runs_read`).
RUN_FIGURES = ("fig02", "fig15", "fig16", "fig19")


def runs_read(ds: xr.Dataset, avg: xr.Dataset) -> list[str]:
    """The run files the single-run figures read (both speed axes pick the same runs), each
    once: what :func:`graindrag.study.record.export_study` keeps extracts of."""
    ctx = Context(ds=ds, avg=avg, vs="v")
    for name in RUN_FIGURES:
        res = draw_figure(name, ctx)
        if res.figure is not None:
            res.figure.clear()
    return list(dict.fromkeys(ctx.runs_used))
