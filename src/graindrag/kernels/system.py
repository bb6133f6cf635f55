"""The arrays of one system, as the engines take them: one named tuple instead of 33 arguments.

:class:`SystemArrays` is a ``typing.NamedTuple``, so Numba passes it to ``njit`` functions as
one argument and reads its fields at no cost (:func:`graindrag.kernels.engine.advance`); the
CUDA engine reads the same fields on the host (:class:`graindrag.kernels.cuda.BatchEngine`).
:meth:`graindrag.simulation.Simulation.arrays` builds it from the arrays the simulation owns.
The fields are views: the engines update them in place (``pairs`` may come back as a larger
array instead, which the caller keeps).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SystemArrays(NamedTuple):
    """Every array the engines read or update; layouts in :mod:`.layout`."""

    dyn: np.ndarray  # (N_DYN, N) positions, velocities, spins
    prop: np.ndarray  # (N_PROP, N) radius, 1/m, 1/I
    gr: np.ndarray  # (N, N_G) the CPU engine's per-grain working rows
    fz: np.ndarray  # (N, N_FZ) frozen-far-field rows
    frc: np.ndarray  # (N_FRC, N) contact forces and torques
    ids: np.ndarray  # (N,) original grain numbers (the CPU engine re-sorts grains)
    ref: np.ndarray  # (2, N) positions at the last list build
    pairs: np.ndarray  # (2, capacity) int32 flat half list of the CPU engine
    seg: np.ndarray  # (threads, 2) each chunk's pair range
    buf: np.ndarray  # (threads, N_FRC, N) per-chunk halo buffers, kept zero
    prims: np.ndarray  # (P, 8) intruder outline primitives
    ist: np.ndarray  # (N_IST,) intruder state
    cp: np.ndarray  # (3, N_CONTACT_PARAMS) contact law per interaction type
    opt: np.ndarray  # (N_OPT,) int64 options
    par: np.ndarray  # (N_PAR,) float64 run parameters
    acc: np.ndarray  # (N_ACC,) intruder accumulators
    faces: np.ndarray  # (faces, N_PROF) per-face sums
    prof: np.ndarray  # (bins, N_PROF) angular profile sums
    stats: np.ndarray  # (N_STATS,) int64 counters
    diag: np.ndarray  # (N_DIAG,) failure diagnostics
    mpar: np.ndarray  # (N_MPAR,) intruder motion parameters (kernels/motion.py)
    # contact history of the spring law, canonical form (kernels/spring.py); unused otherwise
    hkey: np.ndarray  # (capacity,) int64 higher grain number of each contact in touch
    hval: np.ndarray  # (capacity, N_HIST) their history
    hoff: np.ndarray  # (N + 1,) int64 contacts of lower grain number a: hoff[a]:hoff[a+1]
    bhist: np.ndarray  # (N, 4 N_HIST) wall and intruder history per original grain number
    # the bodies after the first (kernels/bodies.py); zero rows for one body
    bprims: np.ndarray  # (P, 8) their outlines end to end
    boff: np.ndarray  # (B + 1,) int64 body b's primitives: bprims[boff[b]:boff[b + 1]]
    bist: np.ndarray  # (B, N_IST) their states
    bmpar: np.ndarray  # (B, L) their motion parameters (rows padded)
    bacc: np.ndarray  # (B, N_ACC) their accumulators
    bfaces: np.ndarray  # (B, faces, N_PROF) their per-face sums
    bprof: np.ndarray  # (B, bins, N_PROF) their angular profile sums
    breach: np.ndarray  # (B,) their bounding radii
