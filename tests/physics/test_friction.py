"""A disk launched along the floor without spin: Coulomb sliding, spin-up, then rolling.

Textbook result for a solid disk (I = m r^2/2) on a plane with kinetic friction mu: the
centre decelerates at mu g, the spin grows at 2 mu g / r, slipping stops at t* = v0/(3 mu g)
and the disk rolls on at 2 v0/3. In the code the floor's lever arm is the distance centre to
contact, l = r - delta0 (delta0 = static overlap), which shifts these by ~delta0/r = 0.15 %.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from graindrag.config import Contact, Grains, Numerics
from graindrag.kernels.layout import FX, VX, VY, W, Y
from graindrag.simulation import Simulation, auto_dt
from graindrag.state import GrainState

KAPPA = Contact().kappa
R_S = 0.5 * Grains().diameters[0]
M_S = Grains().masses[0]
G = 9.81
MU_WALL = 0.27
V0 = 0.5
DELTA0 = (M_S * G / KAPPA) ** (2.0 / 3.0)  # static overlap on the floor, m g = kappa d^1.5
T_STAR = V0 / (3.0 * MU_WALL * G)  # 63 ms


@dataclass
class Track:
    t: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    w: np.ndarray
    fx: np.ndarray
    dt: float


def _launch(every: int = 10, duration: float = 0.1, **contact: object) -> Track:
    st = GrainState.from_arrays(
        np.array([0.02]), np.array([R_S - DELTA0]), np.array([R_S]), np.array([M_S]),
        vx=np.array([V0]),
    )  # fmt: skip
    dt = auto_dt(M_S, KAPPA, 1.0, 50.0)
    sim = Simulation(
        st,
        dt=dt,
        contact=Contact(mu_wall=MU_WALL, **contact),  # mu_grain stays 0.10: the wall's is used
        gravity=G,
        width=0.1,
        numerics=Numerics(threads=1),
    )
    rows: list[tuple[float, ...]] = []

    def record(s: Simulation) -> None:
        d = s.state.dyn
        rows.append((s.time, d[Y, 0], d[VX, 0], d[VY, 0], d[W, 0], s.frc[FX, 0]))

    record(sim)
    sim.attach(record, every=every)
    sim.run(int(duration / dt))
    a = np.array(rows).T
    return Track(*a, dt=dt)


@pytest.fixture(scope="module")
def coulomb() -> Track:
    return _launch()


@pytest.fixture(scope="module")
def regularized() -> Track:
    return _launch(friction="regularized")  # default gamma_t = 0.5 N s/m


def _slip(tr: Track) -> np.ndarray:
    """Surface speed at the contact point, vx + l w (l = r - delta0); 0 when rolling."""
    return tr.vx + (R_S - DELTA0) * tr.w


def test_stays_at_static_overlap(coulomb: Track) -> None:
    # started at the static overlap with vy = 0: no vertical bounce disturbs the friction
    # force mu m g (measured deviation 0 and |vy| ~ 1e-14 m/s)
    assert np.abs(coulomb.y - (R_S - DELTA0)).max() < 0.01 * DELTA0
    assert np.abs(coulomb.vy).max() < 1e-6


def test_sliding_deceleration_and_spin_up(coulomb: Track) -> None:
    tr = coulomb
    sliding = (tr.t > 0.1 * T_STAR) & (tr.t < 0.9 * T_STAR)
    assert sliding.sum() > 100
    accel = np.polyfit(tr.t[sliding], tr.vx[sliding], 1)[0]
    alpha = np.polyfit(tr.t[sliding], tr.w[sliding], 1)[0]
    # Coulomb sliding is exactly mu m g backwards (measured 1.0000 mu g)
    assert -accel / (MU_WALL * G) == pytest.approx(1.0, abs=0.01)
    # spin grows clockwise (w < 0 rolls towards +x); measured 0.9985 (lever r - delta0)
    assert -alpha / (2.0 * MU_WALL * G / R_S) == pytest.approx(1.0, abs=0.01)


def test_transition_to_rolling(coulomb: Track) -> None:
    tr = coulomb
    slip = _slip(tr)
    assert slip[0] == pytest.approx(V0)
    k = int(np.argmax(slip < 1e-3 * V0))
    # slip decays linearly at 3 mu g: measured t = 1.0002 t* (sampling every 10 steps)
    assert tr.t[k] / T_STAR == pytest.approx(1.0, abs=0.03)
    rolling = tr.t > 1.3 * T_STAR
    assert rolling.sum() > 100
    # no slip once rolling: the Coulomb chatter is ~ mu g dt = 2e-5 m/s per step
    assert np.abs(slip[rolling]).max() < 1e-3 * V0
    # rolls at 2/3 v0: measured 0.99904 (the shorter lever predicts 0.99902)
    assert tr.vx[rolling].mean() / (2.0 * V0 / 3.0) == pytest.approx(1.0, abs=0.01)
    # rolling is steady: no systematic friction left
    assert np.ptp(tr.vx[rolling]) < 1e-4 * V0


def test_regularized_friction_rolls_at_same_speed(coulomb: Track, regularized: Track) -> None:
    tr = regularized
    rolling = tr.t > 1.3 * T_STAR
    v_roll = tr.vx[rolling].mean()
    # the regularized law slides like Coulomb (|gamma_t v_t| >> mu F_N) and only differs
    # within |v_t| < mu F_N / gamma_t = 0.2 mm/s of rolling: measured 0.99902 x 2 v0/3
    assert v_roll / (2.0 * V0 / 3.0) == pytest.approx(1.0, abs=0.01)
    assert v_roll / coulomb.vx[coulomb.t > 1.3 * T_STAR].mean() == pytest.approx(1.0, abs=0.01)
    assert np.abs(_slip(tr)[rolling]).max() < 1e-6 * V0  # decays to rounding (no chatter)


def test_regularized_friction_has_no_chatter_at_any_accepted_gamma() -> None:
    """The documented purpose of ``friction="regularized"`` is to remove Coulomb chatter.

    Either Simulation refuses gamma_t (it checks 6 gamma_t dt / m < 1), or the rolling disk
    feels no friction force once it rolls.
    """
    dt = auto_dt(M_S, KAPPA, 1.0, 50.0)
    mu_n = MU_WALL * M_S * G
    # 0.9 m/dt is beyond the stable range and must be refused; 0.99 m/(6 dt) is the largest
    # accepted value and must not chatter
    for gamma_t in (0.9 * M_S / dt, 0.99 * M_S / (6 * dt)):
        try:
            tr = _launch(every=1, friction="regularized", gamma_t=gamma_t)
        except ValueError:
            assert gamma_t > M_S / (6 * dt)
            continue
        rolling = tr.t > 1.3 * T_STAR
        # a stable regularized law leaves a residual force ~1e-16 N; chatter flips +/- mu F_N
        assert np.abs(tr.fx[rolling]).max() < 1e-3 * mu_n
