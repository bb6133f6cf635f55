"""Several rigid bodies in one bed: the bodies after the first, on a body dimension.

The first body (the intruder) keeps its own arrays (``prims``, ``ist``, ``mpar``, ``acc``,
``faces``, ``prof``), so a one-body run is exactly today's. Every further body ``b`` has the
same arrays stacked on a leading body axis:

* ``bprims[boff[b]:boff[b + 1]]``: its outline primitives (the outlines end to end);
* ``bist[b]``: its state (``layout.I_*``); ``bmpar[b]``: its motion parameters and path
  (:mod:`.motion`, rows padded to the longest path; a path is read by its own length);
* ``bacc[b]``, ``bfaces[b]``, ``bprof[b]``: its accumulators, face and angular sums;
* ``breach[b]``: its bounding radius about its reference point.

Each body moves by :func:`.motion.intruder_first_half` / :func:`.motion.intruder_second_half`
and touches grains through :func:`.body.intruder_forces`, the functions the first body uses:
nothing is written twice. Bodies do not touch each other: :func:`bodies_apart` stops the run
when two bounding circles meet (``layout.BODY_CONTACT``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import layout as lay
from .body import intruder_forces
from .motion import intruder_first_half, intruder_second_half
from .neighbors import candidates_stale, intruder_candidates


@nb.njit(cache=True)
def bodies_first_half(bist, bmpar, dt, g):
    """Half kick (free dofs) and drift of every further body, as the first body's."""
    for b in range(bist.shape[0]):
        intruder_first_half(bist[b], bmpar[b], dt, g)


@nb.njit(cache=True)
def bodies_second_half(bist, bmpar, dt, g):
    """Second half kick of every further body's free dofs."""
    for b in range(bist.shape[0]):
        intruder_second_half(bist[b], bmpar[b], dt, g)


@nb.njit(cache=True)
def bodies_candidates(gr, bist, breach, blists, stats, iskin, maxdisp, every):
    """Rebuild the candidate list of each further body that needs it (all when ``every``,
    after a grain-list rebuild), on the first body's rule (:func:`.neighbors.candidates_stale`)."""
    for b in range(bist.shape[0]):
        if every or candidates_stale(bist[b], maxdisp, iskin):
            blists[b] = intruder_candidates(gr, bist[b], stats, breach[b], iskin, maxdisp)


@nb.njit(cache=True)
def bodies_forces(gr, frc, blists, bprims, boff, bist, cp, opt, bacc, bfaces, bprof):
    """Contacts of the grains with every further body, accumulated per body.

    Returns ``(largest overlap / radius, its grain, its body)``.
    """
    wmax = 0.0
    wi = -1
    wb = -1
    for b in range(bist.shape[0]):
        bacc[b, lay.A_STEPS] += 1.0
        v, i = intruder_forces(gr, frc, blists[b], bprims[boff[b] : boff[b + 1]], bist[b], cp,
                               opt, bacc[b], bfaces[b], bprof[b])  # fmt: skip
        if v > wmax:
            wmax = v
            wi = i
            wb = b
    return wmax, wi, wb


@nb.njit(cache=True)
def bodies_apart(ist, reach, bist, breach, diag):
    """``lay.OK`` while no two bodies' bounding circles overlap, else ``lay.BODY_CONTACT``
    with the two bodies (0 the first) and their centres' distance in ``diag``."""
    nb_ = bist.shape[0]
    xs = np.empty(nb_ + 1)
    ys = np.empty(nb_ + 1)
    rs = np.empty(nb_ + 1)
    xs[0] = ist[lay.I_X]
    ys[0] = ist[lay.I_Y]
    rs[0] = reach
    for b in range(nb_):
        xs[b + 1] = bist[b, lay.I_X]
        ys[b + 1] = bist[b, lay.I_Y]
        rs[b + 1] = breach[b]
    for a in range(nb_ + 1):
        for c in range(a + 1, nb_ + 1):
            d = math.hypot(xs[a] - xs[c], ys[a] - ys[c])
            if d < rs[a] + rs[c]:
                diag[lay.D_I] = a
                diag[lay.D_J] = c
                diag[lay.D_VALUE] = d
                return lay.BODY_CONTACT
    return lay.OK
