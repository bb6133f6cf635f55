"""The contact law of Potiguar & Ding (2013), Eqs. (1)-(2): the one place it is written.

Normal force (Hertz with delta^(1/2) damping)::

    F_N = kappa * delta^(3/2) - sigma * (n . v_ij) * delta^(1/2)

with ``n`` the unit normal pointing from body j to body i, ``v_ij = v_i - v_j`` and
``delta`` the overlap. Tangential force (pure Coulomb sliding friction)::

    F_S = -mu * |F_N| * unit(v_s)

with ``v_s`` the relative velocity of the two surfaces at the contact point, including the
spins, exactly the paper's formula: ``v_s = v_ij - (n.v_ij) n - (a_i w_i + a_j w_j) z x n``
where the lever arms ``a_i = d_i r_ij / (d_i + d_j)`` and ``a_j = d_j r_ij / (d_i + d_j)``
split the centre distance in proportion to the diameters. The same lever arms carry the
torques, so friction never creates energy (power = F_S . v_s <= 0).

In 2D ``v_s`` lies along ``t = z x n = (-n_y, n_x)``; all functions work with the scalar
component ``v_t = v_s . t``.

Named options the paper leaves open (documented in ``graindrag.config``):

* ``clamp`` (default True): an attractive normal force (strong damping while separating) is
  clamped at zero. With ``clamp=False`` the force is used as computed and ``|F_N|`` feeds the
  friction, as the paper's formula reads.
* friction model ``COULOMB`` (default, the paper's) or ``REGULARIZED``:
  ``|F_S| = min(mu |F_N|, gamma_t |v_t|)``, which removes the chatter of pure Coulomb
  friction near ``v_t -> 0``.

Flat walls and the intruder are bodies of infinite mass that do not spin; for them the grain's
lever arm is the distance from its centre to the contact point, ``R_i - delta``
(:func:`body_contact`).

Every function here is an ``njit`` helper inlined into its callers; the CUDA engine compiles
the same Python functions for the device (:func:`graindrag.kernels.cuda.device.device`).
"""

from __future__ import annotations

import math

import numba as nb

COULOMB = 0
REGULARIZED = 1

# Columns of a contact parameter row (one row per interaction type).
KAPPA = 0
SIGMA = 1
MU = 2
GAMMA_T = 3
N_CONTACT_PARAMS = 4

# Rows of the contact parameter table.
GRAIN_GRAIN = 0
GRAIN_WALL = 1
GRAIN_INTRUDER = 2


@nb.njit(cache=True, inline="always")
def normal_force(delta: float, vn: float, kappa: float, sigma: float, clamp: bool) -> float:
    """Signed normal force along n (positive = repulsive) for overlap ``delta > 0``."""
    sq = math.sqrt(delta)
    fn = (kappa * delta - sigma * vn) * sq
    if clamp and fn < 0.0:
        fn = 0.0
    return fn


@nb.njit(cache=True, inline="always")
def tangential_force(fn: float, vt: float, mu: float, gamma_t: float, model: int) -> float:
    """Tangential force along t on body i, opposing the surface slip ``vt``."""
    limit = mu * abs(fn)
    if model == REGULARIZED:
        ft = gamma_t * vt
        if ft > limit:
            ft = limit
        elif ft < -limit:
            ft = -limit
        return -ft
    if vt > 0.0:
        return -limit
    if vt < 0.0:
        return limit
    return 0.0


@nb.njit(cache=True, inline="always")
def hertz_energy(delta: float, kappa: float) -> float:
    """Elastic energy stored in a Hertz contact: integral of kappa*delta^(3/2)."""
    return 0.4 * kappa * delta * delta * math.sqrt(delta)


@nb.njit(cache=True, inline="always")
def body_contact(delta, nx, ny, vrx, vry, w, lever, cp, row, clamp, model):
    """Force (fx, fy), torque and signed normal force of a contact with an infinite body.

    ``(nx, ny)`` points from the body to the grain centre; ``(vrx, vry)`` is the grain velocity
    relative to the body's surface; ``lever`` the distance from grain centre to contact;
    ``cp[row]`` the contact parameters of the pair type (GRAIN_WALL, GRAIN_INTRUDER).
    """
    vn = vrx * nx + vry * ny
    tx = -ny
    ty = nx
    vt = vrx * tx + vry * ty - lever * w
    fn = normal_force(delta, vn, cp[row, KAPPA], cp[row, SIGMA], clamp)
    ft = tangential_force(fn, vt, cp[row, MU], cp[row, GAMMA_T], model)
    return fn * nx + ft * tx, fn * ny + ft * ty, -lever * ft, fn
