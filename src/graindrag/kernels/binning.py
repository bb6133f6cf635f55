"""Binning of grains onto a grid in the intruder's frame: the sums behind the flow and
density fields of :mod:`graindrag.measure.fields`."""

from __future__ import annotations

import math

import numba as nb

from .layout import RAD, VX, VY, X, Y


@nb.njit(cache=True)
def bin_window(dyn, prop, cx, cy, x0, y0, cell, count, sum_vx, sum_vy, sum_area):
    """Add each grain whose centre lies in the window to its cell's sums.

    The window's lower-left corner is ``(cx + x0, cy + y0)``; cells are ``cell`` wide; the
    grid shape is that of ``count`` (ny, nx). Area sums use the full disk area at the centre's
    cell, so the area fraction is exact on average over cells larger than a grain.
    """
    ny, nx = count.shape
    n = dyn.shape[1]
    inv = 1.0 / cell
    for i in range(n):
        fx = (dyn[X, i] - cx - x0) * inv
        fy = (dyn[Y, i] - cy - y0) * inv
        if fx < 0.0 or fy < 0.0:
            continue
        ix = int(fx)
        iy = int(fy)
        if ix >= nx or iy >= ny:
            continue
        count[iy, ix] += 1.0
        sum_vx[iy, ix] += dyn[VX, i]
        sum_vy[iy, ix] += dyn[VY, i]
        r = prop[RAD, i]
        sum_area[iy, ix] += math.pi * r * r
