"""The time-step loop: velocity Verlet with rotation, forces, list rebuilds, intruder contacts.

One step of :func:`advance` (the order is the contract the rest of graindrag relies on):

1. half kick ``v += dt/2 (F/m - g e_y)``, ``w += dt/2 T/I`` with the forces of the last step;
   drift ``x += dt v``; the intruder's half kick and drift (:mod:`.motion`; a prescribed
   velocity by default);
2. neighbour lists: the grain list is rebuilt (re-sort + half list) when the largest
   displacement since the last build exceeds skin/2; the intruder candidate list when the
   grains' and the intruder's displacements together exceed the intruder skin;
3. forces at the new positions and the half-step velocities (as LAMMPS does): grain-grain
   pairs of the flat half list in parallel over fixed chunks, with halo buffers for partners
   beyond a chunk (no races, deterministic for a given chunk count), then walls, then the
   intruder contacts (serial, few grains), which also accumulate the intruder's measurements;
   then the intruder's second half kick (:func:`.motion.intruder_second_half`);
4. second half kick, which also checks for non-finite or runaway velocities. Inside one
   :func:`advance` call it is fused with the first half kick of the next step (one memory
   pass, the same arithmetic: :func:`_kicks_drift`).

Further bodies (``[[body]]``, :mod:`.bodies`) come after the intruder in steps 1 and 3: they
drift and kick by the intruder's own motion functions and meet grains through its contact
function; the loop stops with ``BODY_CONTACT`` when two bodies' bounding circles meet.

Velocities are synchronised with positions at the end of each :func:`advance` call. Gravity
enters as an acceleration, so ``frc`` holds contact forces only. Inside a call the loop works
on per-grain rows ``gr`` (``layout.G_X`` ...: one 64-byte cache line per grain), copied from
``dyn``/``prop`` at the start and back at the end.

The per-contact and per-grain arithmetic is not written here but in helpers that the CUDA
engine compiles for the device as well: the pair kinematics (:mod:`.pair`), the walls
(:mod:`.walls`), the intruder contacts and their measurements (:mod:`.body`), and the
Verlet passes (:mod:`.verlet`). The engine takes the system as one
:class:`.system.SystemArrays`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import farfield
from .bodies import (
    bodies_apart,
    bodies_candidates,
    bodies_first_half,
    bodies_forces,
    bodies_second_half,
)
from .body import intruder_forces
from .contact import N_HIST, SPRING
from .contact import body_contact as _body_contact  # noqa: F401 (old name, kept for callers)
from .diagnostics import worst_overlap
from .layout import (  # noqa: F401 (PAR_*, OPT_*: re-exported, the engine's parameter names)
    A_STEPS,
    BODY_CONTACT,
    D_I,
    D_J,
    D_STEP,
    D_VALUE,
    FX,
    FY,
    G_INV_I,
    G_INV_M,
    G_R,
    G_VX,
    G_VY,
    G_W,
    G_X,
    G_Y,
    I_DISP0,
    I_X,
    I_XREF,
    I_Y,
    I_YREF,
    N_DYN,
    N_FZ,
    N_G,
    N_OPT,
    N_PAR,
    NONFINITE,
    OK,
    OPT_CLAMP,
    OPT_FRICTION,
    OPT_FROZEN,
    OPT_INTRUDER,
    OPT_ROLLING,
    OPT_WALLS,
    OVERLAP_BLOWUP,
    PAR_DT,
    PAR_FZ_EVERY,
    PAR_FZ_RADIUS,
    PAR_FZ_SPEED,
    PAR_FZ_WAKE,
    PAR_G,
    PAR_IREACH,
    PAR_ISKIN,
    PAR_MAX_OVERLAP,
    PAR_MAX_SPEED,
    PAR_R_MAX,
    PAR_SKIN,
    PAR_WIDTH,
    S_CAPACITY,
    S_FREEZE_CHECKS,
    S_FREEZES,
    S_INTRUDER_REBUILDS,
    S_LAST_FREEZE,
    S_MOVING_SUM,
    S_NM,
    S_REBUILDS,
    S_STEPS,
    S_WAKE_REBUILDS,
    S_WAKES,
    TQ,
)
from .motion import intruder_first_half, intruder_second_half
from .neighbors import (
    candidates_stale,
    chunk_bounds,
    intruder_candidates,
    rebuild_grain_list,
)
from .pair import PAIR_BLOCK, pair_forces  # noqa: F401 (PAIR_BLOCK: re-exported)
from .spring import intruder_forces_spring, pack_pairs, unpack_pairs, wall_forces_spring
from .verlet import drift, kicks, undo_kick_drift
from .walls import wall_candidates, wall_forces


@nb.njit(cache=True)
def compute_forces(
    gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par, acc, faces,
    prof, excess, diag, hist, bhist, ids, blists, bprims, boff, bist, bacc, bfaces, bprof,
):  # fmt: skip
    """All contact forces at the current state; returns a status code (blow-up check).

    With the spring law the contacts update their history: ``hist`` per pair slot, ``bhist``
    per original grain number (``ids``) for the walls and the intruder (:mod:`.spring`).
    The further bodies (:mod:`.bodies`, none for one body) come after the first.
    """
    spring = opt[OPT_FRICTION] == SPRING
    pair_forces(gr, frc, pairs, seg, buf, n, nm, bnd, cp, opt, par, excess, hist)
    wmax = 0.0
    wa = -1
    wb = -1
    if excess.max() > 0.0:
        wmax, wa, wb = worst_overlap(gr[:, G_X], gr[:, G_Y], gr[:, G_R], pairs, seg)
    if opt[OPT_WALLS] == 1:
        if spring:
            wv, wwi = wall_forces_spring(gr, frc, wl, cp, opt, par, bhist, ids)
        else:
            wv, wwi = wall_forces(gr, frc, wl, cp, opt, par)
        if wv > wmax:
            wmax = wv
            wa = wwi
            wb = -1
    if opt[OPT_INTRUDER] == 1:
        acc[A_STEPS] += 1.0
        if spring:
            iv, iwi = intruder_forces_spring(gr, frc, ilist, prims, ist, cp, opt, acc, faces,
                                             prof, par, bhist, ids)  # fmt: skip
        else:
            iv, iwi = intruder_forces(gr, frc, ilist, prims, ist, cp, opt, acc, faces, prof)
        if iv > wmax:
            wmax = iv
            wa = iwi
            wb = -2
        if bist.shape[0] > 0:
            bv, bwi, bb = bodies_forces(gr, frc, blists, bprims, boff, bist, cp, opt, bacc,
                                        bfaces, bprof)  # fmt: skip
            if bv > wmax:
                wmax = bv
                wa = bwi
                wb = -3 - bb
    if wmax > par[PAR_MAX_OVERLAP]:
        diag[D_I] = wa
        diag[D_J] = wb
        diag[D_VALUE] = wmax
        return OVERLAP_BLOWUP
    return OK


@nb.njit(cache=True, parallel=True)
def _kicks_drift(gr, frc, ref, n, dt, g, nchunk, disp, vmax2, bad, finish, start):
    """The velocity-Verlet passes over the grains, with the forces in ``frc``.

    ``finish``: the second half kick of the last step, flagging in ``bad`` the first grain per
    chunk with a non-finite or runaway synchronised speed. ``start``: the first half kick of
    the next step and the drift, with the per-chunk max squared displacement since the list
    build in ``disp``. Both at once is one memory pass doing the same operations in the same
    order as two, so a run is bitwise the same however it is split into :func:`advance` calls.
    """
    half = 0.5 * dt
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        dmax = 0.0
        flag = -1
        for i in range(bounds[ch], bounds[ch + 1]):
            vxi, vyi, wsp, runaway = kicks(
                gr[i, G_VX], gr[i, G_VY], gr[i, G_W], frc[FX, i], frc[FY, i], frc[TQ, i],
                gr[i, G_INV_M], gr[i, G_INV_I], half, g, vmax2, finish, start,
            )  # fmt: skip
            if runaway and flag < 0:
                flag = i
            gr[i, G_VX] = vxi
            gr[i, G_VY] = vyi
            gr[i, G_W] = wsp
            if start:
                gr[i, G_X], gr[i, G_Y], d2 = drift(
                    gr[i, G_X], gr[i, G_Y], vxi, vyi, dt, ref[0, i], ref[1, i]
                )
                if d2 > dmax:
                    dmax = d2
        disp[ch] = dmax
        bad[ch] = flag


@nb.njit(cache=True)
def _undo_kick_drift(gr, frc, n, dt, g):
    """Take back the drift and first half kick of a step (to report a failure in place)."""
    for i in range(n):
        gr[i, G_X], gr[i, G_Y], gr[i, G_VX], gr[i, G_VY], gr[i, G_W] = undo_kick_drift(
            gr[i, G_X], gr[i, G_Y], gr[i, G_VX], gr[i, G_VY], gr[i, G_W], frc[FX, i],
            frc[FY, i], frc[TQ, i], gr[i, G_INV_M], gr[i, G_INV_I], dt, g,
        )  # fmt: skip


@nb.njit(cache=True)
def _first_bad(gr, bad, diag):
    """NONFINITE with its diagnostics if a chunk flagged a grain, else OK."""
    for c in range(bad.shape[0]):
        if bad[c] >= 0:
            b = bad[c]
            diag[D_I] = b
            diag[D_J] = -1
            diag[D_VALUE] = math.sqrt(gr[b, G_VX] ** 2 + gr[b, G_VY] ** 2)
            return NONFINITE
    return OK


@nb.njit(cache=True)
def _fail(status, step, diag, ids):
    """Record the failing step and turn memory indices into original grain ids."""
    diag[D_STEP] = step
    diag[D_I] = ids[int(diag[D_I])] if diag[D_I] >= 0 else -1
    if diag[D_J] >= 0:
        diag[D_J] = ids[int(diag[D_J])]
    return status


@nb.njit(cache=True, parallel=True)
def copy_rows(dyn, prop, gr, n, nchunk, into_rows):
    """Copy the structure-of-arrays state into the engine's per-grain rows (``into_rows``) or
    back (prop too: a re-sort permutes it)."""
    bounds = chunk_bounds(n, nchunk)
    for ch in nb.prange(nchunk):
        for i in range(bounds[ch], bounds[ch + 1]):
            for f in range(N_G):
                if into_rows:
                    gr[i, f] = dyn[f, i] if f < N_DYN else prop[f - N_DYN, i]
                elif f < N_DYN:
                    dyn[f, i] = gr[i, f]
                else:
                    prop[f - N_DYN, i] = gr[i, f]


@nb.njit(cache=True)
def advance(st, nsteps, init):
    """Run up to ``nsteps`` steps of the system ``st`` (a :class:`.system.SystemArrays`; see
    the module docstring for the order of a step).

    The loop works on ``st.gr``, loaded from ``st.dyn`` and ``st.prop`` at the start and stored
    back before returning; ``st.fz`` holds the frozen-far-field rows (permuted with ``gr``).
    ``init`` rebuilds the lists and computes the forces first (needed after any change of
    the state from outside). Returns ``(status, steps_done, pairs)``; ``pairs`` may be a new,
    larger array than ``st.pairs``. On a blow-up the state is left at the failing step and
    ``st.diag`` describes it. ``st.mpar`` holds the intruder's motion parameters
    (:mod:`.motion`). With the spring law the contact history is read from and written back
    to its canonical form ``st.hkey``, ``st.hval``, ``st.hoff`` and ``st.bhist``
    (:mod:`.spring`).
    """
    return advance_arrays(
        st.dyn, st.prop, st.gr, st.fz, st.frc, st.ids, st.ref, st.pairs, st.seg, st.buf,
        st.prims, st.ist, st.cp, st.opt, st.par, st.acc, st.faces, st.prof, st.stats, st.diag,
        nsteps, init, st.mpar, st.hkey, st.hval, st.hoff, st.bhist, st.bprims, st.boff,
        st.bist, st.bmpar, st.bacc, st.bfaces, st.bprof, st.breach,
    )  # fmt: skip


@nb.njit(cache=True)
def advance_arrays(
    dyn, prop, gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces,
    prof, stats, diag, nsteps, init, mpar, hkey, hval, hoff, bhist, bprims, boff, bist, bmpar,
    bacc, bfaces, bprof, breach,
):  # fmt: skip
    """:func:`advance` with the fields of :class:`.system.SystemArrays` as arguments."""
    n = gr.shape[0]
    nchunk = buf.shape[0]
    copy_rows(dyn, prop, gr, n, nchunk, True)
    status, done, pairs, hist = _steps(
        gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces, prof,
        stats, diag, nsteps, init, mpar, hkey, hval, hoff, bhist, bprims, boff, bist, bmpar,
        bacc, bfaces, bprof, breach,
    )  # fmt: skip
    if opt[OPT_FRICTION] == SPRING:
        pack_pairs(pairs, seg, ids, hist, hkey, hval, hoff)
    copy_rows(dyn, prop, gr, n, nchunk, False)
    return status, done, pairs


@nb.njit(cache=True)
def _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, freeze, recheck,
             work, iwork, hist, hkey, hval, hoff, fresh):  # fmt: skip
    """Grain-list rebuild: the live one, or the frozen far field's partitioned one (with a
    freeze check when ``freeze``; every frozen grain rechecked when ``recheck``, after a change
    from outside). Returns ``(pairs, nm, bnd, hist)``.

    With the spring law the slot history ``hist`` is carried over by grain ids: packed into
    its canonical form before the re-sort (unless ``fresh``: the canonical form is already
    current, at the start of a call) and unpacked into the new list after it
    (:mod:`.spring`); the frozen far field is refused with it (simulation.py).
    """
    n = gr.shape[0]
    nchunk = seg.shape[0]
    stats[S_REBUILDS] += 1
    if opt[OPT_FROZEN] == 0:
        spring = opt[OPT_FRICTION] == SPRING
        if spring and not fresh:
            pack_pairs(pairs, seg, ids, hist, hkey, hval, hoff)
        pairs = rebuild_grain_list(gr, ids, ref, n, par[PAR_R_MAX], par[PAR_SKIN], pairs, seg,
                                   nchunk)  # fmt: skip
        if spring:
            if hist.shape[1] != pairs.shape[1]:
                hist = np.zeros((N_HIST, pairs.shape[1]))
            unpack_pairs(pairs, seg, ids, hkey, hval, hoff, hist)
        return pairs, n, np.empty(0, dtype=np.int64), hist
    first = stats[S_FREEZE_CHECKS] == 0
    interval = (stats[S_STEPS] - stats[S_LAST_FREEZE]) * par[PAR_DT]
    if freeze:
        stats[S_FREEZE_CHECKS] += 1
        stats[S_LAST_FREEZE] = stats[S_STEPS]
    # no intruder: no distance rule
    radius = par[PAR_FZ_RADIUS] + 2.0 * par[PAR_ISKIN] if opt[OPT_INTRUDER] == 1 else 0.0
    pairs, nm, bnd, frozen_now = farfield.rebuild_frozen(
        gr, fz, frc, ids, ref, n, pairs, seg, nchunk, cp, opt[OPT_CLAMP] == 1,
        opt[OPT_WALLS] == 1, par[PAR_WIDTH], par[PAR_G], par[PAR_R_MAX], par[PAR_SKIN],
        ist[I_X], ist[I_Y], radius, par[PAR_FZ_SPEED], par[PAR_FZ_WAKE], freeze, interval,
        first, recheck, work, iwork,
    )  # fmt: skip
    stats[S_FREEZES] += frozen_now
    stats[S_NM] = nm
    return pairs, nm, bnd, hist


@nb.njit(cache=True)
def _relist(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, freeze, work, iwork,
            wl, ilist, hist, hkey, hval, hoff, bist, breach, blists):  # fmt: skip
    """A grain-list rebuild (:func:`_rebuild`) and the wall and intruder candidate lists that
    depend on it (the further bodies' in ``blists``, in place). Returns ``(pairs, nm, bnd,
    wl, ilist, hist)``."""
    pairs, nm, bnd, hist = _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats,
                                    freeze, False, work, iwork, hist, hkey, hval, hoff,
                                    False)  # fmt: skip
    if opt[OPT_WALLS] == 1:
        wl = wall_candidates(gr, nm, par[PAR_WIDTH], par[PAR_SKIN])
    if opt[OPT_INTRUDER] == 1:
        ilist = intruder_candidates(gr, ist, stats, par[PAR_IREACH], par[PAR_ISKIN], 0.0)
        if bist.shape[0] > 0:
            bodies_candidates(gr, bist, breach, blists, stats, par[PAR_ISKIN], 0.0, True)
    return pairs, nm, bnd, wl, ilist, hist


@nb.njit(cache=True)
def _steps(
    gr, fz, frc, ids, ref, pairs, seg, buf, prims, ist, cp, opt, par, acc, faces, prof,
    stats, diag, nsteps, init, mpar, hkey, hval, hoff, bhist, bprims, boff, bist, bmpar, bacc,
    bfaces, bprof, breach,
):  # fmt: skip
    """The step loop of :func:`advance`, on the working copy ``gr``; returns ``(status,
    steps_done, pairs, hist)`` with the slot history ``hist`` of the spring law (empty
    otherwise), which :func:`advance_arrays` packs back into its canonical form.

    With the frozen far field (``opt[OPT_FROZEN]``), three things are added to the order of
    the module docstring, all in :mod:`.farfield`: a freeze check at a rebuild every
    ``PAR_FZ_EVERY`` steps; before the forces, frozen grains near the intruder are woken at
    its candidate rebuild; after the forces, frozen grains whose net force departed from
    their reference are woken, and then the lists and forces of that step are redone (the
    intruder's accumulators restored first) before the second half kick.
    """
    n = gr.shape[0]
    nchunk = buf.shape[0]
    dt = par[PAR_DT]
    g = par[PAR_G]
    skin = par[PAR_SKIN]
    iskin = par[PAR_ISKIN]
    reach = par[PAR_IREACH]
    width = par[PAR_WIDTH]
    vmax2 = par[PAR_MAX_SPEED] ** 2
    has_intruder = opt[OPT_INTRUDER] == 1
    nbody = bist.shape[0]  # further bodies (kernels/bodies.py)
    blists = [np.empty(0, dtype=np.int64) for _ in range(nbody)]
    has_walls = opt[OPT_WALLS] == 1
    frozen = opt[OPT_FROZEN] == 1
    every = int(par[PAR_FZ_EVERY])
    wake_radius = par[PAR_FZ_RADIUS] + iskin
    wake_fraction = par[PAR_FZ_WAKE]
    excess = np.zeros(nchunk)
    disp = np.zeros(nchunk)
    bad = np.full(nchunk, -1, dtype=np.int64)
    ilist = np.empty(0, dtype=np.int64)
    wl = np.empty(0, dtype=np.int64)
    bnd = np.empty(0, dtype=np.int64)
    saved = np.empty(0)
    nm = int(stats[S_NM]) if frozen else n
    # scratch of the partitioned re-sort, reused by every rebuild of this call
    work = np.empty((n if frozen else 0, N_G + N_FZ + 1))
    iwork = np.empty((3, n if frozen else 0), dtype=np.int64)
    maxdisp = 0.0
    spring = opt[OPT_FRICTION] == SPRING
    hist = np.zeros((N_HIST, pairs.shape[1] if spring else 0))
    if init:
        pairs, nm, bnd, hist = _rebuild(gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par,
                                        stats, False, True, work, iwork, hist, hkey, hval, hoff,
                                        True)  # fmt: skip
    else:
        if spring:
            unpack_pairs(pairs, seg, ids, hkey, hval, hoff, hist)
        for i in range(n):
            ddx = gr[i, G_X] - ref[0, i]
            ddy = gr[i, G_Y] - ref[1, i]
            maxdisp = max(maxdisp, math.sqrt(ddx * ddx + ddy * ddy))
        if frozen:
            bnd = farfield.boundary_list(pairs, seg, n, nm)
    if has_walls:
        wl = wall_candidates(gr, nm, width, skin)
    if has_intruder:
        ilist = intruder_candidates(gr, ist, stats, reach, iskin, maxdisp)
        if nbody > 0:
            bodies_candidates(gr, bist, breach, blists, stats, iskin, maxdisp, True)
    if init:
        # forces of the current state, nothing else: the contact history is neither advanced
        # nor extrapolated (the springs' increment taken with dt = 0: the force of the stored
        # springs, as LAMMPS' setup), so a re-initialisation does not count a step's slip twice
        keep = hist.copy()  # empty unless spring
        bkeep = bhist.copy()
        par0 = par
        if spring:
            par0 = par.copy()
            par0[PAR_DT] = 0.0
        status = compute_forces(
            gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par0, acc,
            faces, prof, excess, diag, hist, bhist, ids, blists, bprims, boff, bist, bacc,
            bfaces, bprof,
        )  # fmt: skip
        hist[:] = keep
        bhist[:] = bkeep
        if status != OK:
            return _fail(status, 0, diag, ids), 0, pairs, hist
        if frozen:
            farfield.wake_check(frc, fz, bnd, wake_fraction)  # takes pending references
    # the second half kick of a step is fused with the first of the next (pending)
    pending = False
    for step in range(nsteps):
        if pending:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, True)
            status = _first_bad(gr, bad, diag)
            if status != OK:
                _undo_kick_drift(gr, frc, nm, dt, g)
                return _fail(status, step, diag, ids), step, pairs, hist
        else:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, False, True)
        intruder_first_half(ist, mpar, dt, g)
        if nbody > 0:
            bodies_first_half(bist, bmpar, dt, g)
            if bodies_apart(ist, reach, bist, breach, diag) != OK:
                diag[D_STEP] = step
                return BODY_CONTACT, step, pairs, hist
        maxdisp = math.sqrt(disp.max())
        freeze_due = frozen and stats[S_STEPS] - stats[S_LAST_FREEZE] >= every
        relisted = False
        if 2.0 * maxdisp > skin or freeze_due:
            pairs, nm, bnd, wl, ilist, hist = _relist(
                gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, freeze_due, work,
                iwork, wl, ilist, hist, hkey, hval, hoff, bist, breach, blists,
            )  # fmt: skip
            # fmt: skip
            maxdisp = 0.0
            relisted = has_intruder
        elif has_intruder:
            if candidates_stale(ist, maxdisp, iskin):
                ilist = intruder_candidates(gr, ist, stats, reach, iskin, maxdisp)
                relisted = True
            if nbody > 0:
                bodies_candidates(gr, bist, breach, blists, stats, iskin, maxdisp, False)
        if frozen and relisted:
            # the candidate list was just rebuilt: wake what the intruder approaches
            woke = farfield.wake_near(gr, fz, n, nm, ist[I_X], ist[I_Y], wake_radius)
            if woke > 0:
                stats[S_WAKES] += woke
                stats[S_WAKE_REBUILDS] += 1
                pairs, nm, bnd, wl, ilist, hist = _relist(
                    gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, False, work,
                    iwork, wl, ilist, hist, hkey, hval, hoff, bist, breach, blists,
                )  # fmt: skip
                maxdisp = 0.0
        if frozen:
            saved = np.concatenate((acc, faces.ravel(), prof.ravel()))
        status = compute_forces(
            gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par, acc,
            faces, prof, excess, diag, hist, bhist, ids, blists, bprims, boff, bist, bacc,
            bfaces, bprof,
        )  # fmt: skip
        if frozen and status == OK:
            woke = farfield.wake_check(frc, fz, bnd, wake_fraction)
            while woke > 0:
                stats[S_WAKES] += woke
                stats[S_WAKE_REBUILDS] += 1
                _restore(saved, acc, faces, prof)
                pairs, nm, bnd, wl, ilist, hist = _relist(
                    gr, fz, frc, ids, ref, pairs, seg, ist, cp, opt, par, stats, False, work,
                    iwork, wl, ilist, hist, hkey, hval, hoff, bist, breach, blists,
                )  # fmt: skip
                maxdisp = 0.0
                status = compute_forces(
                    gr, frc, pairs, seg, buf, wl, ilist, prims, ist, n, nm, bnd, cp, opt, par,
                    acc, faces, prof, excess, diag, hist, bhist, ids, blists, bprims, boff, bist,
                    bacc, bfaces, bprof,
                )  # fmt: skip
                if status != OK:
                    break
                woke = farfield.wake_check(frc, fz, bnd, wake_fraction)
        stats[S_STEPS] += 1
        stats[S_MOVING_SUM] += nm
        intruder_second_half(ist, mpar, dt, g)
        if nbody > 0:
            bodies_second_half(bist, bmpar, dt, g)
        if status != OK:
            _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, False)
            return _fail(status, step + 1, diag, ids), step + 1, pairs, hist
        pending = True
    if pending:
        _kicks_drift(gr, frc, ref, nm, dt, g, nchunk, disp, vmax2, bad, True, False)
        status = _first_bad(gr, bad, diag)
        if status != OK:
            return _fail(status, nsteps, diag, ids), nsteps, pairs, hist
    stats[S_CAPACITY] = pairs.shape[1]
    stats[S_NM] = nm
    return OK, nsteps, pairs, hist


@nb.njit(cache=True)
def _restore(saved, acc, faces, prof):
    """Put back the intruder accumulators saved before a force evaluation that is redone."""
    na = acc.shape[0]
    nf = faces.size
    acc[:] = saved[:na]
    faces.ravel()[:] = saved[na : na + nf]
    prof.ravel()[:] = saved[na + nf :]
