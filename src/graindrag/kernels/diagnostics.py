"""Energies and contact statistics computed from the neighbour list (tests, settling)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact import hertz_energy
from .layout import RAD, X, Y


@nb.njit(cache=True)
def elastic_energy(dyn, prop, nbr, nnb, kappa, kappa_wall, width, walls):
    """Hertz energy stored in grain-grain and grain-wall contacts (intruder excluded)."""
    n = dyn.shape[1]
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    e = 0.0
    for i in range(n):
        for k in range(nnb[i]):
            j = nbr[i, k]
            s = r[i] + r[j]
            d2 = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
            if d2 < s * s:
                e += hertz_energy(s - math.sqrt(d2), kappa)
        if walls:
            for delta in (r[i] - y[i], r[i] - x[i], r[i] - (width - x[i])):
                if delta > 0.0:
                    e += hertz_energy(delta, kappa_wall)
    return e


@nb.njit(cache=True)
def contact_counts(dyn, prop, nbr, nnb):
    """Number of grain-grain contacts of each grain (both partners counted)."""
    n = dyn.shape[1]
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    z = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for k in range(nnb[i]):
            j = nbr[i, k]
            s = r[i] + r[j]
            if (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2 < s * s:
                z[i] += 1
                z[j] += 1
    return z
