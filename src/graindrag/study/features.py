"""Features of the seed-averaged curves: extrema, sign changes, the trail-onset speeds.

Trail onset (Sec. IV): the estimate V* = sqrt((d + d_I) g / 2) with d the mean grain
diameter (paper: 37.5 cm/s) is set beside three measured regime changes, each the speed at
which a quantity first falls halfway from its value at the slowest speed to its mean over the
fastest third of the speeds (linear interpolation between grid speeds, NaN where it does not
fall): the total contact number (Fig. 18), the fraction of contacts on the rear half
``|phi| > pi/2`` (Fig. 14: at high V contacts only on the leading side), and the wake
density, the mean number density in a box one intruder radius R deep behind the rear point
(``-2R < x < -R``, ``|y| < R/2``, intruder frame) over the packed density (75th percentile
of the window's cells that hold grains), ~1 without a trail and ~0 in the trail of Fig. 15.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ..physics import trail_onset_speed
from .fits import _Cells

__all__ = [
    "curve_extremum",
    "curve_features",
    "halfway_speed",
    "parabola_vertex",
    "rear_contact_fraction",
    "sign_change",
    "trail_onset",
]


def _finite_sorted(x: np.ndarray, y: np.ndarray, *more: np.ndarray) -> list[np.ndarray]:
    """``x, y, *more`` at the points where ``y`` is finite, in increasing ``x``."""
    ok = np.isfinite(np.asarray(y, float))
    cols = [np.asarray(a, float)[ok] for a in (x, y, *more)]
    order = np.argsort(cols[0])
    return [c[order] for c in cols]


def halfway_speed(speeds: np.ndarray, values: np.ndarray) -> float:
    """First speed where ``values`` falls halfway from the slowest-speed value to the mean of
    the fastest third; linear interpolation; NaN if it never falls, or below 3 points (with
    two, the halfway point is their midpoint whatever the data)."""
    v, y = _finite_sorted(speeds, values)
    if v.size < 3:
        return math.nan
    k = max(1, int(math.ceil(v.size / 3)))
    low, high = y[0], float(np.mean(y[-k:]))
    if not high < low:
        return math.nan
    target = 0.5 * (low + high)
    for i in range(1, v.size):
        if y[i] <= target:
            y0, y1 = y[i - 1], y[i]
            return float(v[i - 1] + (y0 - target) / (y0 - y1) * (v[i] - v[i - 1]))
    return math.nan


def parabola_vertex(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Vertex ``(x_v, y_v)`` of the parabola through three points (any spacing); NaN when
    they lie on a line."""
    (x0, x1, x2), (y0, y1, y2) = np.asarray(x, float), np.asarray(y, float)
    denom = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom
    b = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / denom
    if not (math.isfinite(a) and a != 0.0):
        return math.nan, math.nan
    xv = -b / (2.0 * a)
    yv = y1 + a * (xv - x1) ** 2 + (2.0 * a * x1 + b) * (xv - x1)
    return float(xv), float(yv)


def curve_extremum(x: np.ndarray, y: np.ndarray, kind: str) -> tuple[float, float, bool]:
    """Where a sampled curve has its minimum (``kind="min"``) or maximum: ``(at, value,
    interior)``.

    An extreme grid point with a neighbour on each side is refined to the vertex of the
    parabola through the three (kept within them); one at the end of the range is returned
    as it is, with ``interior`` False: the extremum may lie beyond the points run. NaN
    below 3 finite points.
    """
    xs, ys = _finite_sorted(x, y)
    if xs.size < 3:
        return math.nan, math.nan, False
    i = int(np.argmin(ys) if kind == "min" else np.argmax(ys))
    if i in (0, xs.size - 1):
        return float(xs[i]), float(ys[i]), False
    xv, yv = parabola_vertex(xs[i - 1 : i + 2], ys[i - 1 : i + 2])
    if not math.isfinite(xv):
        return float(xs[i]), float(ys[i]), True
    return float(np.clip(xv, xs[i - 1], xs[i + 1])), yv, True


def sign_change(
    x: np.ndarray, y: np.ndarray, err: np.ndarray | None = None, sigmas: float = 2.0
) -> tuple[float, float]:
    """The first sign change of a sampled curve, between points beyond ``sigmas`` error bars
    of zero: ``(at, direction)``.

    ``at`` interpolates linearly between the last such point of one sign and the first of
    the other; ``direction`` is +1 (negative to positive with growing x) or -1. Points
    within their errors of zero do not count, so noise about zero is not a sign change.
    Without error bars every nonzero point counts. NaN, NaN: no sign change.
    """
    e = np.zeros_like(np.asarray(y, float)) if err is None else np.asarray(err, float)
    xs, ys, es = _finite_sorted(x, y, np.where(np.isfinite(e), e, 0.0))
    sure = (np.abs(ys) > sigmas * es) & (ys != 0.0)
    xs, ys = xs[sure], ys[sure]
    for i in range(1, xs.size):
        if np.sign(ys[i]) != np.sign(ys[i - 1]):
            at = xs[i - 1] + ys[i - 1] / (ys[i - 1] - ys[i]) * (xs[i] - xs[i - 1])
            return float(at), float(np.sign(ys[i]))
    return math.nan, math.nan


def curve_features(avg: xr.Dataset, var: str, along: str) -> xr.Dataset:
    """Characteristic points of ``var`` against ``along`` for each combination of the other
    grid dims: ``min_at``, ``min_value``, ``min_interior``, the same for ``max``
    (:func:`curve_extremum`), ``zero_at`` and ``zero_direction`` (:func:`sign_change`, at 2
    error bars) and ``n_points``. The paper's characteristic numbers are such points: the deep
    circle's lift turning at 82.4 cm/s, the half circle's lift minimum near D = 18.8 cm and
    its change of sign near D = 15 cm at 61.8 cm/s."""
    cells = _Cells(avg, var, along)
    keys = ("min_at", "min_value", "min_interior", "max_at", "max_value", "max_interior")
    res = cells.empty(*keys, "zero_at", "zero_direction", "n_points")
    for idx, x, y, err in cells:
        res["n_points"][idx] = np.isfinite(y).sum()
        for kind in ("min", "max"):
            at, value, interior = curve_extremum(x, y, kind)
            res[f"{kind}_at"][idx], res[f"{kind}_value"][idx] = at, value
            res[f"{kind}_interior"][idx] = float(interior) if math.isfinite(at) else math.nan
        res["zero_at"][idx], res["zero_direction"][idx] = sign_change(x, y, err)
    return cells.dataset(res)


def rear_contact_fraction(avg: xr.Dataset) -> xr.DataArray:
    """Fraction of the contact number on the rear half ``|phi| > pi/2`` of the intruder."""
    n = avg["profile_contacts"]
    rear = n.where(np.abs(avg["phi"]) > 0.5 * np.pi).sum("phi", min_count=1)
    return rear / n.sum("phi", min_count=1)


def trail_onset(avg: xr.Dataset) -> xr.Dataset:
    """Estimated and measured trail-onset speeds per (shape, depth) (see the module doc)."""
    v = avg["speed"].values
    estimate = trail_onset_speed(
        avg.attrs["d_grain_mean"], avg.attrs["d_intruder"], avg.attrs["gravity"]
    )
    criteria = {"v_contacts": avg["contacts"]}
    if "profile_contacts" in avg:
        criteria["v_rear_contacts"] = rear_contact_fraction(avg)
    if "wake_density" in avg:
        criteria["v_wake_density"] = avg["wake_density"]
    out = xr.Dataset(coords={"shape": avg["shape"], "depth": avg["depth"]})
    shape = (avg.sizes["shape"], avg.sizes["depth"])
    out["v_estimate"] = (("shape", "depth"), np.full(shape, estimate))
    for name, da in criteria.items():
        arr = da.transpose("shape", "depth", "speed").values
        out[name] = (
            ("shape", "depth"),
            np.array(
                [[halfway_speed(v, arr[i, j]) for j in range(shape[1])] for i in range(shape[0])]
            ),
        )
    for var in out.data_vars.values():
        var.attrs["units"] = "m s-1"
    return out
