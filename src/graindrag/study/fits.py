"""Fits of the seed-averaged curves, with uncertainties.

Fits (:func:`fit_along`) are weighted linear least squares with sigma = the error bar
``X_err`` of :func:`average` (the standard error over seeds, floored by the runs' own
time-averaging error):
parameter errors from the covariance ``(X^T W X)^-1``, scaled up (never down) by the reduced
chi-square where the points scatter more than their error bars allow (Birge ratio); without
usable error bars the fit is unweighted and the covariance scaled by the residual variance.
Models: drag = a + b V^2 per (shape, depth) (Figs. 3-5), drag = c + e D per (shape, speed)
(Figs. 6, 7), top and bottom lift = a + b V^2 per (shape, depth) (Fig. 17, "quadratic fits").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

__all__ = [
    "LINEAR",
    "QUADRATIC",
    "Fit",
    "fit_along",
    "fit_drag_depth",
    "fit_drag_power",
    "fit_drag_speed",
    "fit_lift_speed",
    "linear_fit",
    "power_fit",
]


@dataclass
class Fit:
    """A linear least-squares fit: parameter values, errors and covariance, chi-square."""

    names: tuple[str, ...]
    values: np.ndarray
    errors: np.ndarray
    cov: np.ndarray
    chi2: float
    dof: int
    weighted: bool

    @property
    def chi2_red(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else math.nan

    def __getitem__(self, name: str) -> tuple[float, float]:
        i = self.names.index(name)
        return float(self.values[i]), float(self.errors[i])


def linear_fit(
    design: np.ndarray, y: np.ndarray, sigma: np.ndarray | None, names: Sequence[str]
) -> Fit:
    """Least squares of ``y = design @ p`` (weighted by ``1/sigma^2`` where usable).

    Errors: ``(X^T W X)^-1`` scaled by the reduced chi-square when that exceeds 1 (weighted),
    or ``s^2 (X^T X)^-1`` with the residual variance ``s^2`` (unweighted); NaN without a
    degree of freedom for the residual variance.
    """
    X = np.asarray(design, dtype=float)
    y = np.asarray(y, dtype=float)
    n, p = X.shape
    if n < p:
        raise ValueError(f"{n} points cannot fix {p} parameters")
    weighted = sigma is not None and bool(np.all(np.isfinite(sigma)) and np.all(sigma > 0))
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2 if weighted else np.ones(n)
    xtwx = X.T @ (w[:, None] * X)
    cov = np.linalg.pinv(xtwx)
    values = cov @ (X.T @ (w * y))
    resid = y - X @ values
    chi2 = float(np.sum(w * resid**2))
    dof = n - p
    if weighted:
        if dof > 0 and chi2 / dof > 1.0:
            cov = cov * (chi2 / dof)
    else:
        cov = cov * (chi2 / dof) if dof > 0 else np.full_like(cov, np.nan)
    errors = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return Fit(tuple(names), values, errors, cov, chi2, dof, weighted)


Model = tuple[tuple[str, ...], Callable[[np.ndarray], np.ndarray]]
#: ``y = a + b V^2`` (quadratic drag law, Figs. 3-5 and 17).
QUADRATIC: Model = (("a", "b"), lambda v: np.column_stack([np.ones_like(v), v**2]))
#: ``y = c + e D`` (hydrostatic drag, Figs. 6-7).
LINEAR: Model = (("c", "e"), lambda d: np.column_stack([np.ones_like(d), d]))


def fit_along(avg: xr.Dataset, var: str, along: str, model: Model) -> xr.Dataset:
    """Fit ``var`` against coordinate ``along`` for each combination of the other grid dims.

    Returns ``<param>``, ``<param>_err``, ``chi2_red``, ``n_points`` and ``weighted`` over the
    remaining dims; NaN where fewer points than parameters are present.
    """
    names, features = model

    def fit(x: np.ndarray, y: np.ndarray, sigma: np.ndarray | None) -> Fit:
        return linear_fit(features(x), y, sigma, names)

    out = _fit_each(avg, var, along, names, fit, len(names))
    out.attrs["model"] = _model_text(names, along)
    return out


def _fit_each(
    avg: xr.Dataset,
    var: str,
    along: str,
    names: Sequence[str],
    fit: Callable[[np.ndarray, np.ndarray, np.ndarray | None], Fit],
    min_points: int,
) -> xr.Dataset:
    """``fit(x, y, sigma)`` of ``var`` against ``along`` for each combination of the other
    dims (sigma: the error bars where all are usable, else None); NaN below ``min_points``
    points or where the fit raises ``RuntimeError``/``ValueError`` (no convergence)."""
    cells = _Cells(avg, var, along)
    res = cells.empty(*names, *(f"{n}_err" for n in names), "chi2_red", "n_points", "weighted")
    for idx, x, y, s in cells:
        ok = np.isfinite(y)
        res["n_points"][idx] = ok.sum()
        if ok.sum() < min_points:
            continue
        sigma = s[ok] if s is not None and np.all(np.isfinite(s[ok]) & (s[ok] > 0)) else None
        try:
            result = fit(x[ok], y[ok], sigma)
        except (RuntimeError, ValueError):
            continue
        for name in names:
            res[name][idx], res[f"{name}_err"][idx] = result[name]
        res["chi2_red"][idx] = result.chi2_red
        res["weighted"][idx] = float(result.weighted)
    return cells.dataset(res)


class _Cells:
    """The curves of ``var`` against ``along``, one per combination of the other grid dims:
    iterating gives ``(index, x, y, error bars or None)``; :meth:`dataset` gathers per-cell
    results into a Dataset over those dims."""

    def __init__(self, avg: xr.Dataset, var: str, along: str) -> None:
        self.y = avg[var].transpose(..., along)
        err_name = f"{var}_err" if f"{var}_err" in avg else f"{var}_sem"
        self.err = avg[err_name].transpose(..., along) if err_name in avg else None
        self.x = avg[along].values
        self.dims = [d for d in self.y.dims if d != along]
        self.shape = tuple(avg.sizes[d] for d in self.dims)
        self.coords = {d: avg[d] for d in self.dims}
        self.var, self.along = var, along

    def empty(self, *keys: str) -> dict[str, np.ndarray]:
        """One NaN array per result key, shaped like the cells."""
        return {k: np.full(self.shape, np.nan) for k in keys}

    def __iter__(self) -> Iterator[tuple[tuple[int, ...], np.ndarray, np.ndarray, Any]]:
        for idx in np.ndindex(*self.shape):
            err = self.err.values[idx] if self.err is not None else None
            yield idx, self.x, self.y.values[idx], err

    def dataset(self, res: dict[str, np.ndarray]) -> xr.Dataset:
        out = xr.Dataset({k: (tuple(self.dims), v) for k, v in res.items()}, coords=self.coords)
        out.attrs.update(variable=self.var, along=self.along)
        return out


def _model_text(names: Sequence[str], along: str) -> str:
    sym = {"speed": "V", "depth": "D"}.get(along, along)
    return (
        f"{names[0]} + {names[1]} {sym}^2"
        if names == ("a", "b")
        else f"{names[0]} + {names[1]} {sym}"
    )


def fit_drag_speed(avg: xr.Dataset) -> xr.Dataset:
    """drag = a + b V^2 per (shape, depth)."""
    return fit_along(avg, "drag", "speed", QUADRATIC)


def power_fit(v: np.ndarray, y: np.ndarray, sigma: np.ndarray | None) -> Fit:
    """Least squares of ``y = a + b v^n`` with a free exponent ``n`` (a nonlinear fit).

    Started from the quadratic fit (n = 2), with ``n`` kept in (0.2, 6); errors follow
    :func:`linear_fit`'s convention (scaled up by the reduced chi-square when it exceeds 1,
    from the residual variance when unweighted). Needs 4 points for a residual degree of
    freedom; raises ``ValueError`` with fewer than 3.
    """
    from scipy.optimize import curve_fit

    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    if v.size < 3:
        raise ValueError(f"{v.size} points cannot fix 3 parameters")
    weighted = sigma is not None and bool(np.all(np.isfinite(sigma)) and np.all(sigma > 0))
    start = linear_fit(QUADRATIC[1](v), y, sigma if weighted else None, QUADRATIC[0])
    scale = float(np.max(v))  # fit in v / max(v): b keeps the size of the data

    def model(x: np.ndarray, a: float, b: float, n: float) -> np.ndarray:
        return a + b * (x / scale) ** n

    p0 = (start.values[0], start.values[1] * scale**2, 2.0)
    bounds = ([-np.inf, -np.inf, 0.2], [np.inf, np.inf, 6.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an undetermined covariance comes back as inf
        values, cov = curve_fit(
            model, v, y, p0=p0, sigma=sigma if weighted else None,
            absolute_sigma=weighted, bounds=bounds, maxfev=20000,
        )  # fmt: skip
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2 if weighted else np.ones(v.size)
    chi2 = float(np.sum(w * (y - model(v, *values)) ** 2))
    dof = v.size - 3
    if weighted and dof > 0 and chi2 / dof > 1.0:
        cov = cov * (chi2 / dof)
    if not weighted and dof <= 0:
        cov = np.full_like(cov, np.nan)
    # back to b of y = a + b v^n (v in its own units)
    jac = np.diag([1.0, scale ** -values[2], 1.0])
    jac[1, 2] = -values[1] * scale ** -values[2] * math.log(scale)
    values = np.array([values[0], values[1] * scale ** -values[2], values[2]])
    cov = jac @ cov @ jac.T
    errors = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return Fit(("a", "b", "n"), values, errors, cov, chi2, dof, weighted)


def fit_drag_power(avg: xr.Dataset) -> xr.Dataset:
    """drag = a + b V^n with a free exponent n, per (shape, depth); NaN below 4 speeds."""
    out = _fit_each(avg, "drag", "speed", ("a", "b", "n"), power_fit, 4)
    out.attrs["model"] = "a + b V^n"
    return out


def fit_drag_depth(avg: xr.Dataset) -> xr.Dataset:
    """drag = c + e D per (shape, speed)."""
    return fit_along(avg, "drag", "depth", LINEAR)


def fit_lift_speed(avg: xr.Dataset, part: str) -> xr.Dataset:
    """lift_<part> = a + b V^2 per (shape, depth), ``part`` = top or bottom."""
    if part not in ("top", "bottom"):
        raise ValueError(f"part must be top or bottom, got {part!r}")
    return fit_along(avg, f"lift_{part}", "speed", QUADRATIC)
