"""Energies and contact statistics computed from the neighbour list (tests, settling)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact import hertz_energy
from .layout import RAD, X, Y


@nb.njit(cache=True)
def listed_overlaps(x, y, r, pairs, seg):
    """``(i, j, overlap)`` of every pair of the flat list (overlap < 0: the pair is apart)."""
    total = 0
    for c in range(seg.shape[0]):
        total += max(seg[c, 1] - seg[c, 0], 0)
    ii = np.empty(total, dtype=np.int64)
    jj = np.empty(total, dtype=np.int64)
    overlap = np.empty(total)
    k = 0
    for c in range(seg.shape[0]):
        for p in range(seg[c, 0], seg[c, 1]):
            i = pairs[0, p]
            j = pairs[1, p]
            ii[k] = i
            jj[k] = j
            overlap[k] = r[i] + r[j] - math.hypot(x[i] - x[j], y[i] - y[j])
            k += 1
    return ii, jj, overlap


@nb.njit(cache=True)
def elastic_energy(dyn, prop, pairs, seg, kappa, kappa_wall, width, walls):
    """Hertz energy stored in grain-grain and grain-wall contacts (intruder excluded)."""
    n = dyn.shape[1]
    x = dyn[X]
    y = dyn[Y]
    r = prop[RAD]
    e = 0.0
    for delta in listed_overlaps(x, y, r, pairs, seg)[2]:
        if delta > 0.0:
            e += hertz_energy(delta, kappa)
    if walls:
        for i in range(n):
            for delta in (r[i] - y[i], r[i] - x[i], r[i] - (width - x[i])):
                if delta > 0.0:
                    e += hertz_energy(delta, kappa_wall)
    return e


@nb.njit(cache=True)
def contact_counts(dyn, prop, pairs, seg):
    """Number of grain-grain contacts of each grain (both partners counted)."""
    z = np.zeros(dyn.shape[1], dtype=np.int64)
    ii, jj, overlap = listed_overlaps(dyn[X], dyn[Y], prop[RAD], pairs, seg)
    for k in range(overlap.shape[0]):
        if overlap[k] > 0.0:
            z[ii[k]] += 1
            z[jj[k]] += 1
    return z


@nb.njit(cache=True)
def worst_overlap(x, y, r, pairs, seg):
    """Largest overlap / smaller radius over the listed pairs, with the pair (0, -1, -1 if
    no pair overlaps)."""
    ii, jj, overlap = listed_overlaps(x, y, r, pairs, seg)
    worst = 0.0
    wi = -1
    wj = -1
    for k in range(overlap.shape[0]):
        ratio = overlap[k] / min(r[ii[k]], r[jj[k]])
        if ratio > worst:
            worst = ratio
            wi = ii[k]
            wj = jj[k]
    return worst, wi, wj


@nb.njit(cache=True)
def max_overlap_ratio(dyn, prop, pairs, seg):
    """Largest grain-grain overlap divided by the smaller radius (0 without contacts)."""
    return worst_overlap(dyn[X], dyn[Y], prop[RAD], pairs, seg)[0]
