"""The time-step loop: velocity Verlet with rotation, forces, list rebuilds, intruder contacts.

One step of :func:`advance` (the order is the contract the rest of graindrag relies on):

1. half kick ``v += dt/2 (F/m - g e_y)``, ``w += dt/2 T/I`` with the forces of the last step;
   drift ``x += dt v``; the intruder moves with its prescribed velocity;
2. neighbour lists: the grain list is rebuilt (re-sort + half list) when the largest
   displacement since the last build exceeds skin/2; the intruder candidate list when the
   grains' and the intruder's displacements together exceed the intruder skin;
3. forces at the new positions and the half-step velocities (as LAMMPS does): grain-grain
   pairs in parallel over fixed chunks into per-chunk buffers (no races, deterministic for a
   given chunk count), then walls, then the intruder contacts (serial, few grains), which also
   accumulate the intruder's measurements;
4. second half kick, which also checks for non-finite or runaway velocities.

Velocities are synchronised with positions at the end of each step. Gravity enters as an
acceleration, so ``frc`` holds contact forces only.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .contact import (
    GAMMA_T,
    GRAIN_GRAIN,
    GRAIN_INTRUDER,
    GRAIN_WALL,
    KAPPA,
    MU,
    SIGMA,
    normal_force,
    tangential_force,
)
from .geometry import closest_point
from .layout import (
    A_FX,
    A_FX_BOT,
    A_FX_TOP,
    A_FY,
    A_FY_BOT,
    A_FY_TOP,
    A_N,
    A_N_BOT,
    A_N_TOP,
    A_STEPS,
    A_TQ,
    D_I,
    D_J,
    D_STEP,
    D_VALUE,
    FX,
    FY,
    I_DISP0,
    I_VX,
    I_VY,
    I_X,
    I_XREF,
    I_Y,
    I_YREF,
    INV_I,
    INV_M,
    NONFINITE,
    OK,
    OVERLAP_BLOWUP,
    P_FX,
    P_FY,
    P_N,
    RAD,
    S_CAPACITY,
    S_INTRUDER_REBUILDS,
    S_REBUILDS,
    S_STEPS,
    TQ,
    VX,
    VY,
    W,
    X,
    Y,
)
from .neighbors import build_intruder_list, chunk_bounds, rebuild_grain_list

# Indices into the float64 run-parameter vector ``par``.
PAR_DT = 0
PAR_G = 1
PAR_WIDTH = 2  # right wall at x = width (left wall at x = 0, floor at y = 0)
PAR_SKIN = 3
PAR_ISKIN = 4  # skin of the intruder candidate list
PAR_R_MAX = 5
PAR_IREACH = 6  # intruder bounding radius about its reference point
PAR_MAX_OVERLAP = 7  # blow-up threshold: overlap / radius of the smaller body
PAR_MAX_SPEED = 8  # blow-up threshold on grain speed (m/s)
N_PAR = 9

# Indices into the int64 option vector ``opt``.
OPT_CLAMP = 0  # 1: clamp attractive normal force at zero
OPT_FRICTION = 1  # contact.COULOMB or contact.REGULARIZED
OPT_WALLS = 2  # 1: walls present
OPT_INTRUDER = 3  # 1: intruder present
N_OPT = 4


@nb.njit(cache=True, inline="always")
def _body_contact(delta, nx, ny, vrx, vry, w, lever, cp, row, clamp, model):
    """Force (fx, fy), torque and signed normal force of a contact with an infinite body.

    ``(nx, ny)`` points from the body to the grain centre; ``(vrx, vry)`` is the grain velocity
    relative to the body's surface; ``lever`` the distance from grain centre to contact.
    """
    vn = vrx * nx + vry * ny
    tx = -ny
    ty = nx
    vt = vrx * tx + vry * ty - lever * w
    fn = normal_force(delta, vn, cp[row, KAPPA], cp[row, SIGMA], clamp)
    ft = tangential_force(fn, vt, cp[row, MU], cp[row, GAMMA_T], model)
    return fn * nx + ft * tx, fn * ny + ft * ty, -lever * ft, fn


@nb.njit(cache=True, parallel=True)
def pair_forces(dyn, prop, frc, nbr, nnb, buf, n, cp, opt, par, worst, worst_i, worst_j):
    """Grain-grain contact forces of the half list, into ``frc`` (overwritten).

    Grains are split into fixed contiguous chunks, one per thread. A chunk writes ``frc``
    only inside its own index range; a partner j beyond it (j > i, and near i in memory since
    grains are sorted by cell) goes to the chunk's halo buffer ``buf[c]``, folded into ``frc``
    afterwards in chunk order. No races, and results depend on the chunk count only. The
    largest overlap/radius of each chunk is written to ``worst`` for the blow-up check.
    """
    nchunk = buf.shape[0]
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    kappa = cp[GRAIN_GRAIN, KAPPA]
    sigma = cp[GRAIN_GRAIN, SIGMA]
    mu = cp[GRAIN_GRAIN, MU]
    gamma_t = cp[GRAIN_GRAIN, GAMMA_T]
    x = dyn[X]
    y = dyn[Y]
    vx = dyn[VX]
    vy = dyn[VY]
    w = dyn[W]
    r = prop[RAD]
    fxa = frc[FX]
    fya = frc[FY]
    tqa = frc[TQ]
    bounds = chunk_bounds(n, nchunk)
    band = np.zeros(nchunk, dtype=np.int64)
    for ch in nb.prange(nchunk):
        lo = bounds[ch]
        hi = bounds[ch + 1]
        halo = buf[ch]
        for i in range(lo, hi):
            fxa[i] = 0.0
            fya[i] = 0.0
            tqa[i] = 0.0
        top = hi
        wmax = 0.0
        wi = -1
        wj = -1
        for i in range(lo, hi):
            xi = x[i]
            yi = y[i]
            ri = r[i]
            vxi = vx[i]
            vyi = vy[i]
            wi_spin = w[i]
            fxi = 0.0
            fyi = 0.0
            tqi = 0.0
            for k in range(nnb[i]):
                j = nbr[i, k]
                dx = xi - x[j]
                dy = yi - y[j]
                rj = r[j]
                s = ri + rj
                r2 = dx * dx + dy * dy
                if r2 >= s * s:
                    continue
                dist = math.sqrt(r2)
                delta = s - dist
                if delta > wmax * min(ri, rj):
                    wmax = delta / min(ri, rj)
                    wi = i
                    wj = j
                if dist == 0.0:
                    continue
                inv = 1.0 / dist
                nxp = dx * inv
                nyp = dy * inv
                vrx = vxi - vx[j]
                vry = vyi - vy[j]
                vn = vrx * nxp + vry * nyp
                lever = dist / s
                ai = ri * lever
                aj = rj * lever
                vt = -vrx * nyp + vry * nxp - (ai * wi_spin + aj * w[j])
                fn = normal_force(delta, vn, kappa, sigma, clamp)
                ft = tangential_force(fn, vt, mu, gamma_t, model)
                fx = fn * nxp - ft * nyp
                fy = fn * nyp + ft * nxp
                fxi += fx
                fyi += fy
                tqi -= ai * ft
                if j < hi:
                    fxa[j] -= fx
                    fya[j] -= fy
                    tqa[j] -= aj * ft
                else:
                    halo[0, j] -= fx
                    halo[1, j] -= fy
                    halo[2, j] -= aj * ft
                    if j >= top:
                        top = j + 1
            fxa[i] += fxi
            fya[i] += fyi
            tqa[i] += tqi
        band[ch] = top
        worst[ch] = wmax
        worst_i[ch] = wi
        worst_j[ch] = wj
    for ch in range(nchunk):
        for j in range(bounds[ch + 1], band[ch]):
            for f in range(3):
                frc[f, j] += buf[ch, f, j]
                buf[ch, f, j] = 0.0


@nb.njit(cache=True)
def wall_forces(dyn, prop, frc, n, cp, opt, par):
    """Flat walls of infinite mass at x = 0, x = width and the floor y = 0 (no lid).

    Returns the largest overlap/radius and the grain index where it occurs.
    """
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    width = par[PAR_WIDTH]
    wmax = 0.0
    wi = -1
    for i in range(n):
        ri = prop[RAD, i]
        xi = dyn[X, i]
        yi = dyn[Y, i]
        vxi = dyn[VX, i]
        vyi = dyn[VY, i]
        wsp = dyn[W, i]
        # floor: normal +y
        delta = ri - yi
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, 0.0, 1.0, vxi, vyi, wsp, max(yi, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
        # left wall: normal +x
        delta = ri - xi
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, 1.0, 0.0, vxi, vyi, wsp, max(xi, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
        # right wall: normal -x
        gap = width - xi
        delta = ri - gap
        if delta > 0.0:
            fx, fy, tq, _ = _body_contact(
                delta, -1.0, 0.0, vxi, vyi, wsp, max(gap, 0.0), cp, GRAIN_WALL, clamp, model
            )
            frc[FX, i] += fx
            frc[FY, i] += fy
            frc[TQ, i] += tq
            if delta / ri > wmax:
                wmax = delta / ri
                wi = i
    return wmax, wi


@nb.njit(cache=True)
def intruder_forces(dyn, prop, frc, ilist, prims, ist, cp, opt, acc, faces, prof):
    """Contacts of the candidate grains with the intruder outline; accumulate measurements.

    The force on the intruder is minus the sum of the forces it exerts on the grains. A
    contact is on the top half when its contact point lies above the horizontal line through
    the reference point (on the line: by the direction of the grain, e.g. a flat bottom face).
    Angular bins cover phi in [-pi, pi), phi = atan2 of the contact point about the reference
    point, 0 at the leading point for motion along +x, counter-clockwise.
    Returns the largest overlap/radius and the grain index where it occurs.
    """
    clamp = opt[OPT_CLAMP] == 1
    model = opt[OPT_FRICTION]
    ix = ist[I_X]
    iy = ist[I_Y]
    ivx = ist[I_VX]
    ivy = ist[I_VY]
    nbins = prof.shape[0]
    wmax = 0.0
    wi = -1
    scale = 1e-12 * (1.0 + abs(ix) + abs(iy))
    for m in range(ilist.shape[0]):
        i = ilist[m]
        rad = prop[RAD, i]
        px = dyn[X, i] - ix
        py = dyn[Y, i] - iy
        cx, cy, nx, ny, sd, k = closest_point(prims, px, py)
        delta = rad - sd
        if delta <= 0.0:
            continue
        lever = max(sd, 0.0)
        fx, fy, tq, _ = _body_contact(
            delta,
            nx,
            ny,
            dyn[VX, i] - ivx,
            dyn[VY, i] - ivy,
            dyn[W, i],
            lever,
            cp,
            GRAIN_INTRUDER,
            clamp,
            model,
        )
        frc[FX, i] += fx
        frc[FY, i] += fy
        frc[TQ, i] += tq
        if delta / rad > wmax:
            wmax = delta / rad
            wi = i
        # reaction on the intruder, applied at the contact point
        bx = -fx
        by = -fy
        acc[A_FX] += bx
        acc[A_FY] += by
        acc[A_TQ] += cx * by - cy * bx
        acc[A_N] += 1.0
        top = cy > scale or (cy >= -scale and ny > 0.0)
        if top:
            acc[A_FX_TOP] += bx
            acc[A_FY_TOP] += by
            acc[A_N_TOP] += 1.0
        else:
            acc[A_FX_BOT] += bx
            acc[A_FY_BOT] += by
            acc[A_N_BOT] += 1.0
        f = int(prims[k, 7])
        faces[f, P_FX] += bx
        faces[f, P_FY] += by
        faces[f, P_N] += 1.0
        phi = math.atan2(cy, cx)
        b = int((phi + math.pi) * (nbins / (2.0 * math.pi)))
        if b >= nbins:
            b = nbins - 1
        elif b < 0:
            b = 0
        prof[b, P_FX] += bx
        prof[b, P_FY] += by
        prof[b, P_N] += 1.0
    return wmax, wi


@nb.njit(cache=True)
def compute_forces(
    dyn, prop, frc, nbr, nnb, buf, ilist, prims, ist, n, cp, opt, par, acc, faces, prof,
    worst, worst_i, worst_j, diag,
):  # fmt: skip
    """All contact forces at the current state; returns a status code (blow-up check)."""
    pair_forces(dyn, prop, frc, nbr, nnb, buf, n, cp, opt, par, worst, worst_i, worst_j)
    wmax = 0.0
    wa = -1
    wb = -1
    for c in range(worst.shape[0]):
        if worst[c] > wmax:
            wmax = worst[c]
            wa = worst_i[c]
            wb = worst_j[c]
    if opt[OPT_WALLS] == 1:
        wv, wwi = wall_forces(dyn, prop, frc, n, cp, opt, par)
        if wv > wmax:
            wmax = wv
            wa = wwi
            wb = -1
    if opt[OPT_INTRUDER] == 1:
        acc[A_STEPS] += 1.0
        iv, iwi = intruder_forces(dyn, prop, frc, ilist, prims, ist, cp, opt, acc, faces, prof)
        if iv > wmax:
            wmax = iv
            wa = iwi
            wb = -2
    if wmax > par[PAR_MAX_OVERLAP]:
        diag[D_I] = wa
        diag[D_J] = wb
        diag[D_VALUE] = wmax
        return OVERLAP_BLOWUP
    return OK


@nb.njit(cache=True, parallel=True)
def _kick_drift(dyn, prop, frc, ref, n, dt, g, nchunk, disp):
    """Half kick then drift; per-chunk max squared displacement since the list build."""
    half = 0.5 * dt
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        dmax = 0.0
        for i in range(bounds[ch], bounds[ch + 1]):
            inv_m = prop[INV_M, i]
            vxi = dyn[VX, i] + half * frc[FX, i] * inv_m
            vyi = dyn[VY, i] + half * (frc[FY, i] * inv_m - g)
            dyn[W, i] += half * frc[TQ, i] * prop[INV_I, i]
            dyn[VX, i] = vxi
            dyn[VY, i] = vyi
            xi = dyn[X, i] + dt * vxi
            yi = dyn[Y, i] + dt * vyi
            dyn[X, i] = xi
            dyn[Y, i] = yi
            ddx = xi - ref[0, i]
            ddy = yi - ref[1, i]
            d2 = ddx * ddx + ddy * ddy
            if d2 > dmax:
                dmax = d2
        disp[ch] = dmax


@nb.njit(cache=True, parallel=True)
def _kick(dyn, prop, frc, n, dt, g, nchunk, vmax2, bad):
    """Second half kick; flags the first grain per chunk with a non-finite or runaway speed."""
    half = 0.5 * dt
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        flag = -1
        for i in range(bounds[ch], bounds[ch + 1]):
            inv_m = prop[INV_M, i]
            vxi = dyn[VX, i] + half * frc[FX, i] * inv_m
            vyi = dyn[VY, i] + half * (frc[FY, i] * inv_m - g)
            dyn[W, i] += half * frc[TQ, i] * prop[INV_I, i]
            dyn[VX, i] = vxi
            dyn[VY, i] = vyi
            s2 = vxi * vxi + vyi * vyi
            if not (s2 <= vmax2) and flag < 0:
                flag = i
        bad[ch] = flag


@nb.njit(cache=True)
def _intruder_candidates(dyn, prop, ist, stats, reach, iskin, maxdisp):
    """Rebuild the intruder's candidate list; remember where and how far grains had moved."""
    n = dyn.shape[1]
    ilist = build_intruder_list(dyn, prop, n, ist[I_X], ist[I_Y], reach, iskin)
    ist[I_XREF] = ist[I_X]
    ist[I_YREF] = ist[I_Y]
    ist[I_DISP0] = maxdisp
    stats[S_INTRUDER_REBUILDS] += 1
    return ilist


@nb.njit(cache=True)
def _fail(status, step, diag, ids):
    """Record the failing step and turn memory indices into original grain ids."""
    diag[D_STEP] = step
    diag[D_I] = ids[int(diag[D_I])] if diag[D_I] >= 0 else -1
    if diag[D_J] >= 0:
        diag[D_J] = ids[int(diag[D_J])]
    return status


@nb.njit(cache=True)
def advance(
    dyn, prop, frc, ids, ref, nbr, nnb, buf, prims, ist, cp, opt, par, acc, faces, prof,
    stats, diag, nsteps, init,
):  # fmt: skip
    """Run up to ``nsteps`` steps (see the module docstring for the order).

    ``init`` rebuilds the lists and computes the forces first (needed after any change of the
    state from outside). Returns ``(status, steps_done, nbr)``; ``nbr`` may be a new, larger
    array. On a blow-up the state is left at the failing step and ``diag`` describes it.
    """
    n = dyn.shape[1]
    nchunk = buf.shape[0]
    dt = par[PAR_DT]
    g = par[PAR_G]
    skin = par[PAR_SKIN]
    iskin = par[PAR_ISKIN]
    r_max = par[PAR_R_MAX]
    reach = par[PAR_IREACH]
    vmax2 = par[PAR_MAX_SPEED] ** 2
    has_intruder = opt[OPT_INTRUDER] == 1
    worst = np.zeros(nchunk)
    worst_i = np.full(nchunk, -1, dtype=np.int64)
    worst_j = np.full(nchunk, -1, dtype=np.int64)
    disp = np.zeros(nchunk)
    bad = np.full(nchunk, -1, dtype=np.int64)
    ilist = np.empty(0, dtype=np.int64)
    maxdisp = 0.0
    if init:
        nbr = rebuild_grain_list(dyn, prop, ids, ref, n, r_max, skin, nbr, nnb, nchunk)
        stats[S_REBUILDS] += 1
    else:
        for i in range(n):
            ddx = dyn[X, i] - ref[0, i]
            ddy = dyn[Y, i] - ref[1, i]
            maxdisp = max(maxdisp, math.sqrt(ddx * ddx + ddy * ddy))
    if has_intruder:
        ilist = _intruder_candidates(dyn, prop, ist, stats, reach, iskin, maxdisp)
    # step -1 (only with init) computes the forces of the current state, nothing else
    for step in range(-1 if init else 0, nsteps):
        if step >= 0:
            _kick_drift(dyn, prop, frc, ref, n, dt, g, nchunk, disp)
            ist[I_X] += dt * ist[I_VX]
            ist[I_Y] += dt * ist[I_VY]
            maxdisp = math.sqrt(disp.max())
            if 2.0 * maxdisp > skin:
                nbr = rebuild_grain_list(dyn, prop, ids, ref, n, r_max, skin, nbr, nnb, nchunk)
                stats[S_REBUILDS] += 1
                maxdisp = 0.0
                if has_intruder:
                    ilist = _intruder_candidates(dyn, prop, ist, stats, reach, iskin, 0.0)
            elif has_intruder:
                moved = math.hypot(ist[I_X] - ist[I_XREF], ist[I_Y] - ist[I_YREF])
                if moved + maxdisp + ist[I_DISP0] > iskin:
                    ilist = _intruder_candidates(dyn, prop, ist, stats, reach, iskin, maxdisp)
        status = compute_forces(
            dyn, prop, frc, nbr, nnb, buf, ilist, prims, ist, n, cp, opt, par, acc, faces,
            prof, worst, worst_i, worst_j, diag,
        )  # fmt: skip
        if step < 0:
            if status != OK:
                return _fail(status, 0, diag, ids), 0, nbr
            continue
        _kick(dyn, prop, frc, n, dt, g, nchunk, vmax2, bad)
        if status == OK:
            for c in range(nchunk):
                if bad[c] >= 0:
                    b = bad[c]
                    status = NONFINITE
                    diag[D_I] = b
                    diag[D_J] = -1
                    diag[D_VALUE] = math.sqrt(dyn[VX, b] ** 2 + dyn[VY, b] ** 2)
                    break
        stats[S_STEPS] += 1
        if status != OK:
            return _fail(status, step + 1, diag, ids), step + 1, nbr
    stats[S_CAPACITY] = nbr.shape[1]
    return OK, nsteps, nbr
