"""Energies and contact statistics computed from the neighbour list (tests, settling)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact import hertz_energy
from .layout import RAD, X, Y


@nb.njit(cache=True)
def elastic_energy(dyn, prop, pairs, seg, kappa, kappa_wall, width, walls):
    """Hertz energy stored in grain-grain and grain-wall contacts (intruder excluded)."""
    n = dyn.shape[1]
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    e = 0.0
    for c in range(seg.shape[0]):
        for p in range(seg[c, 0], seg[c, 1]):
            i = pairs[0, p]
            j = pairs[1, p]
            s = r[i] + r[j]
            d2 = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
            if d2 < s * s:
                e += hertz_energy(s - math.sqrt(d2), kappa)
    for i in range(n):
        if walls:
            for delta in (r[i] - y[i], r[i] - x[i], r[i] - (width - x[i])):
                if delta > 0.0:
                    e += hertz_energy(delta, kappa_wall)
    return e


@nb.njit(cache=True)
def contact_counts(dyn, prop, pairs, seg):
    """Number of grain-grain contacts of each grain (both partners counted)."""
    n = dyn.shape[1]
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    z = np.zeros(n, dtype=np.int64)
    for c in range(seg.shape[0]):
        for p in range(seg[c, 0], seg[c, 1]):
            i = pairs[0, p]
            j = pairs[1, p]
            s = r[i] + r[j]
            if (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2 < s * s:
                z[i] += 1
                z[j] += 1
    return z


@nb.njit(cache=True)
def max_overlap_ratio(dyn, prop, pairs, seg):
    """Largest grain-grain overlap divided by the smaller radius (0 without contacts)."""
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    worst = 0.0
    for c in range(seg.shape[0]):
        for p in range(seg[c, 0], seg[c, 1]):
            i = pairs[0, p]
            j = pairs[1, p]
            delta = r[i] + r[j] - math.hypot(x[i] - x[j], y[i] - y[j])
            worst = max(worst, delta / min(r[i], r[j]))
    return worst
