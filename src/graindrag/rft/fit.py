"""Fits of the RFT model to alpha tables: Fourier coefficients, generic scale, dynamic term.

An alpha table is an ``xr.Dataset`` over ``(beta, gamma)`` (graindrag's angles, radians)
with ``alpha_x``, ``alpha_y`` (N/m^2, graindrag's frame) and their standard errors
``alpha_x_err``, ``alpha_y_err``; NaN marks a missing cell.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import xarray as xr

from .model import GENERIC, GENERIC_X, GENERIC_Z, NAMES, coefficient_vector, design_rows

Basis = Literal["full", "generic"]


def _stack(table: xr.Dataset) -> tuple[np.ndarray, ...]:
    """Flattened (beta, gamma, alpha_x, alpha_y, err_x, err_y) over the finite cells."""
    b, g = xr.broadcast(table["beta"], table["gamma"])
    cols = [b.values.ravel(), g.values.ravel()]
    for name in ("alpha_x", "alpha_y", "alpha_x_err", "alpha_y_err"):
        cols.append(table[name].transpose(*b.dims).values.ravel())
    ok = np.all(np.isfinite(np.column_stack(cols[:4])), axis=1)
    return tuple(c[ok] for c in cols)


def _weights(err: np.ndarray, values: np.ndarray) -> np.ndarray:
    """1/sigma; cells without a usable error get the median error of the others (or 1)."""
    err = np.where(np.isfinite(err) & (err > 0.0), err, np.nan)
    fill = np.nanmedian(err) if np.any(np.isfinite(err)) else max(np.std(values), 1.0)
    return 1.0 / np.where(np.isfinite(err), err, fill)


def fit_coefficients(table: xr.Dataset, basis: Basis = "full") -> xr.Dataset:
    """Weighted linear least squares of the Fourier coefficients, with uncertainties.

    ``basis="full"``: all 9 + 9 terms; ``"generic"``: only the 5 + 4 terms of the generic
    medium. The covariance is (A^T W A)^-1 scaled by the reduced chi^2 when that exceeds 1
    (scatter beyond the stated errors widens the uncertainty, never narrows it).
    Returns ``coef``, ``coef_err`` over ``name`` (all 18 names, unused ones 0 +- 0),
    ``chi2_reduced``, ``rms_residual`` and ``points``.
    """
    if basis not in ("full", "generic"):
        raise ValueError(f"basis must be 'full' or 'generic', got {basis!r}")
    beta, gamma, ax, ay, ex, ey = _stack(table)
    m_x, m_y = design_rows(beta, gamma)
    used = [n for n in NAMES if basis == "full" or n in GENERIC_Z + GENERIC_X]
    cols = [NAMES.index(n) for n in used]
    a = np.concatenate([m_x, m_y])[:, cols]
    y = np.concatenate([ax, ay])
    w = np.concatenate([_weights(ex, ax), _weights(ey, ay)])
    if a.shape[0] <= len(cols):
        raise ValueError(
            f"the table has {a.shape[0]} finite alpha values, the {basis} basis needs more than "
            f"{len(cols)}"
        )
    aw, yw = a * w[:, None], y * w
    sol, *_ = np.linalg.lstsq(aw, yw, rcond=None)
    resid = yw - aw @ sol
    dof = a.shape[0] - len(cols)
    chi2 = float(resid @ resid / dof)
    cov = np.linalg.pinv(aw.T @ aw) * max(chi2, 1.0)
    coef = np.zeros(len(NAMES))
    err = np.zeros(len(NAMES))
    coef[cols] = sol
    err[cols] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    rms = float(np.sqrt(np.mean((y - a @ sol) ** 2)))
    return xr.Dataset(
        {
            "coef": ("name", coef, {"units": "N/m^2"}),
            "coef_err": ("name", err, {"units": "N/m^2", "long_name": "1-sigma"}),
            "chi2_reduced": ((), chi2),
            "rms_residual": ((), rms, {"units": "N/m^2"}),
            "points": ((), int(a.shape[0])),
        },
        coords={"name": list(NAMES)},
        attrs={"basis": basis},
    )


def compare_generic(table: xr.Dataset) -> xr.Dataset:
    """Scale ``zeta`` (least squares alpha ~ zeta alpha_generic, N/m^2) and the Pearson
    correlation of the table's alpha with the generic shape (both components pooled)."""
    beta, gamma, ax, ay, ex, ey = _stack(table)
    m_x, m_y = design_rows(beta, gamma)
    g = coefficient_vector(GENERIC)
    gen = np.concatenate([m_x @ g, m_y @ g])
    dem = np.concatenate([ax, ay])
    err = np.concatenate([ex, ey])
    zeta = float(gen @ dem / (gen @ gen))
    resid = dem - zeta * gen
    dof = max(dem.size - 1, 1)
    zeta_err = float(math.sqrt(resid @ resid / dof / (gen @ gen)))
    corr = float(np.corrcoef(gen, dem)[0, 1]) if dem.size > 1 else math.nan
    corr_x = float(np.corrcoef(m_x @ g, ax)[0, 1]) if ax.size > 1 else math.nan
    corr_y = float(np.corrcoef(m_y @ g, ay)[0, 1]) if ay.size > 1 else math.nan
    del err
    return xr.Dataset(
        {
            "zeta": ((), zeta, {"units": "N/m^2"}),
            "zeta_err": ((), zeta_err, {"units": "N/m^2"}),
            "correlation": ((), corr),
            "correlation_x": ((), corr_x),
            "correlation_z": ((), corr_y),
        }
    )


def fit_dynamic(excess: np.ndarray, geometry: np.ndarray) -> tuple[float, float]:
    """Least squares lambda of ``excess ~ lambda * geometry`` with its standard error.

    ``excess`` (n, 2): DEM force minus the quasi-static force (N); ``geometry`` (n, 2): the
    dynamic RFT force at lambda = 1 (``-rho sum (v . n)^2 n ds``, N) for the same runs.
    """
    x = np.asarray(geometry, dtype=float).ravel()
    y = np.asarray(excess, dtype=float).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 2 or not x @ x > 0.0:
        return math.nan, math.nan
    lam = float(x @ y / (x @ x))
    resid = y - lam * x
    err = float(math.sqrt(resid @ resid / max(x.size - 1, 1) / (x @ x)))
    return lam, err
