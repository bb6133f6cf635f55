"""The Cundall-Strack spring law (contact.tangential='spring') and rolling resistance.

The inclined plane is a long thin rectangle (the intruder, held still) turned by ``th``; one
grain of the paper's small species sits on its top face at its static overlap. Textbook
results, with ``l = R - delta0`` the lever arm of the contact (delta0/R ~ 1e-3):

* a grain that cannot spin (1/I = 0: a block) stays at rest for tan th < mu, and slides at
  ``g (sin th - mu cos th)`` above;
* a solid disk (I = m R^2/2) rolls without slip for tan th < 3 mu, at
  ``g sin th / (1 + I/(m l^2)) ~ 2/3 g sin th``, and above that slides at the Coulomb
  acceleration while it spins up at ``mu m g cos th l / I``;
* with rolling resistance mu_r it stays at rest for tan th < mu_r (the rolling torque holds
  the friction torque), and above rolls at ``g (sin th - mu_r (R/l) cos th) / (1 + I/(m l^2))``.

The paper's pure Coulomb law has no static part: the block "at rest" chatters, and its
half-step velocity w maps to w + dt (g sin th - mu g cos th sign(w)), a rotation of the
interval (-dt(a_f - a_g), dt(a_f + a_g)] whose mean is dt g sin th. So it creeps down the
slope at ``g dt sin th`` (0.06 mm/s here), however large mu is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from graindrag import intruder as shapes
from graindrag.config import Contact, Grains, Numerics
from graindrag.kernels.contact import H_SX, N_HIST
from graindrag.kernels.layout import INV_I, VX, VY, W, X, Y
from graindrag.kernels.spring import B_INTRUDER
from graindrag.simulation import Simulation, auto_dt
from graindrag.state import GrainState

KAPPA = Contact().kappa
R = 0.5 * Grains().diameters[0]
M = Grains().masses[0]
G = 9.81
PLATE = 0.08  # length of the inclined plane (m)
THICK = 0.004
DT = auto_dt(M, KAPPA, 1.0, 25.0)  # the default step rule: t_c / 25 at 1 m/s


@dataclass
class Slope:
    """Position along the slope (+ = down), normal gap, spin against time."""

    t: np.ndarray
    s: np.ndarray
    w: np.ndarray
    lever: float
    sim: Simulation


def _incline(th: float, mu: float, duration: float, spin: bool = True, every: int = 20,
             **contact: object) -> Slope:  # fmt: skip
    """One grain released at rest on the plane tilted by ``th`` (grain-plane friction mu)."""
    delta0 = (M * G * math.cos(th) / KAPPA) ** (2.0 / 3.0)  # static overlap, kappa d^1.5 = N
    c, s = math.cos(th), math.sin(th)
    half = np.array([[-0.5 * PLATE, -0.5 * THICK], [0.5 * PLATE, -0.5 * THICK],
                     [0.5 * PLATE, 0.5 * THICK], [-0.5 * PLATE, 0.5 * THICK]])  # fmt: skip
    verts = half @ np.array([[c, s], [-s, c]])  # turned by th, counter-clockwise
    body = shapes.polygon(verts)
    centre = (0.05, 0.05)
    up = np.array([-s, c])  # normal of the top face
    down = np.array([-c, -s])  # down the slope
    lever = R - delta0
    p0 = np.array(centre) + (0.5 * THICK + lever) * up + 0.25 * PLATE * (-down)
    st = GrainState.from_arrays(p0[:1], p0[1:], np.array([R]), np.array([M]))
    if not spin:
        st.prop[INV_I] = 0.0  # infinite inertia: a block that slides without rolling
    sim = Simulation(
        st, dt=DT, contact=Contact(mu_intruder=mu, **contact), gravity=G, intruder=body,
        intruder_position=centre, numerics=Numerics(threads=1),
    )  # fmt: skip
    rows: list[tuple[float, float, float]] = []

    def record(sm: Simulation) -> None:
        d = sm.state.dyn
        rows.append((sm.time, float(np.dot([d[X, 0], d[Y, 0]] - p0, down)), float(d[W, 0])))

    record(sim)
    sim.attach(record, every=every)
    sim.run(int(duration / DT))
    t, pos, w = np.array(rows).T
    return Slope(t, pos, w, lever, sim)


def _k_t() -> float:
    """The default linear k_t of the paper's grains (physics.default_tangential_stiffness)."""
    from graindrag.physics import default_tangential_stiffness

    return default_tangential_stiffness(KAPPA, M)


def _acceleration(tr: Slope, after: float) -> float:
    """Twice the quadratic coefficient of a fit s(t) over t > after."""
    keep = tr.t > after
    return float(2.0 * np.polyfit(tr.t[keep], tr.s[keep], 2)[0])


# ------------------------------------------------------------------ the block (no spin)
def test_block_below_atan_mu_rests_with_the_spring() -> None:
    th, mu = math.radians(20.0), 0.5  # tan th = 0.36 < mu
    stretch = M * G * math.sin(th) / _k_t()
    # released with the spring unstretched, the block would swing to twice the stretch
    # m g sin th / k_t = 0.23 um, but 2 m g sin th > mu m g cos th: it slips once, by about
    # a stretch, and then sticks. The default damping (gamma_t = sigma sqrt(delta)) is light,
    # so it still oscillates (period 2 pi sqrt(m/k_t) = 1.6 ms), but it does not drift: the
    # mean position is the same in the two halves of 20-100 ms, where pure Coulomb friction
    # creeps 2.4 um (next test)
    tr = _incline(th, mu, 0.1, spin=False, tangential="spring")
    assert tr.s.max() < 4.0 * stretch
    a, b = np.array_split(tr.s[tr.t > 0.02], 2)
    assert abs(b.mean() - a.mean()) < 0.01e-6
    # with 50 times the damping the oscillation dies (e-fold 13 ms): at rest, and the spring
    # holds the load m g sin th
    tr = _incline(th, mu, 0.1, spin=False, tangential="spring", gamma_t_ratio=50.0)
    late = tr.s[tr.t > 0.08]
    assert np.ptp(late) < 0.01 * stretch
    spring = np.hypot(*tr.sim.bhist[0, B_INTRUDER * N_HIST + H_SX :][:2])
    assert spring == pytest.approx(stretch, rel=1e-3)  # the normal force's rest: 1e-3


def test_block_below_atan_mu_creeps_with_pure_coulomb() -> None:
    th, mu = math.radians(20.0), 0.5
    tr = _incline(th, mu, 0.1, spin=False)  # the paper's law, the default
    late = tr.t > 0.02
    speed = np.polyfit(tr.t[late], tr.s[late], 1)[0]
    expected = G * DT * math.sin(th)  # mean half-step velocity of the chatter (docstring)
    # 5%: the mean of the rotation over the ~5000 steps fitted is within a step's velocity
    # jump over the number of distinct points of its orbit, and the normal force carries the
    # small oscillation left from the release
    assert speed == pytest.approx(expected, rel=0.05)


def test_block_above_atan_mu_slides_at_the_coulomb_acceleration() -> None:
    th, mu = math.radians(35.0), 0.5  # tan th = 0.70 > mu
    for law in ("spring", "coulomb"):
        tr = _incline(th, mu, 0.05, spin=False, tangential=law)
        expected = G * (math.sin(th) - mu * math.cos(th))  # 1.61 m/s^2
        # 0.5%: the normal force carries the release's normal oscillation (light damping)
        # of relative amplitude < 1e-3; the spring's sliding force is mu |F_n| exactly
        assert _acceleration(tr, 0.005) == pytest.approx(expected, rel=5e-3), law


# ------------------------------------------------------------------ the rolling disk
def test_disk_rolls_without_slip_below_three_mu() -> None:
    th, mu = math.radians(20.0), 0.5  # tan th = 0.36 < 3 mu
    tr = _incline(th, mu, 0.05, tangential="spring")
    ratio = 0.5 * R**2 / tr.lever**2  # I / (m l^2)
    expected = G * math.sin(th) / (1.0 + ratio)  # ~ 2/3 g sin th = 2.24 m/s^2
    # 0.3%: as above, plus the spring's stretch, which follows the rolling without slip
    assert _acceleration(tr, 0.005) == pytest.approx(expected, rel=3e-3)
    # no slip: the contact point is at rest, v = l w (rolling down to the left: w > 0), but
    # for the oscillation of the spring released unloaded (light damping): 2% at 20 ms
    slope_v = np.gradient(tr.s, tr.t)
    late = tr.t > 0.02
    assert np.allclose(slope_v[late], tr.lever * tr.w[late], rtol=0.02)


def test_disk_slides_and_spins_up_above_three_mu() -> None:
    th, mu = math.radians(35.0), 0.1  # tan th = 0.70 > 3 mu
    tr = _incline(th, mu, 0.05, tangential="spring")
    expected = G * (math.sin(th) - mu * math.cos(th))
    assert _acceleration(tr, 0.005) == pytest.approx(expected, rel=5e-3)
    alpha = mu * M * G * math.cos(th) * tr.lever / (0.5 * M * R**2)  # spin-up, rolling sense
    late = tr.t > 0.005
    assert np.polyfit(tr.t[late], tr.w[late], 1)[0] == pytest.approx(alpha, rel=5e-3)


# ------------------------------------------------------------------ rolling resistance
def test_disk_with_rolling_resistance_rests_below_mu_r() -> None:
    th, mu, mu_r = math.radians(4.0), 0.5, 0.1  # tan th = 0.07 < mu_r
    # held by the rolling spring (default k_r = k_t; damping 50 sigma sqrt(delta) as above):
    # at rest after 80 ms but for a dying oscillation of the rolling spring (3 nm, less than
    # a tenth of the tangential stretch m g sin th / k_t = 45 nm)
    tr = _incline(th, mu, 0.1, tangential="spring", rolling="sds", mu_r=mu_r,
                  gamma_t_ratio=50.0)  # fmt: skip
    late = tr.t > 0.08
    stretch = M * G * math.sin(th) / _k_t()
    assert np.ptp(tr.s[late]) < 0.1 * stretch
    assert np.abs(tr.w[late]).max() < 5e-3  # rad/s: that oscillation, 7 um/s at most
    # without it the same disk rolls off (2/3 g sin th = 0.46 m/s^2: 2 mm in 0.1 s)
    free = _incline(th, mu, 0.1, tangential="spring")
    assert free.s[-1] > 1e-3


@pytest.mark.parametrize("model", ["sds", "constant"])
def test_disk_rolls_against_rolling_resistance_above_mu_r(model: str) -> None:
    th, mu, mu_r = math.radians(20.0), 0.5, 0.1  # mu_r < tan th < mu: rolls, no slip
    tr = _incline(th, mu, 0.05, tangential="spring", rolling=model, mu_r=mu_r)
    ratio = 0.5 * R**2 / tr.lever**2
    expected = G * (math.sin(th) - mu_r * R / tr.lever * math.cos(th)) / (1.0 + ratio)
    # 0.5%: as for the free disk; the resisting torque is mu_r R |F_n| once the rolling
    # spring slides (sds) or at once (constant)
    assert _acceleration(tr, 0.005) == pytest.approx(expected, rel=5e-3)


# ------------------------------------------------------------------ oblique impact
def _oblique_ode(vn: float, vt: float, mu: float, k_t: float) -> tuple[np.ndarray, float]:
    """Two equal disks meeting at relative normal speed ``vn`` and tangential ``vt``, the
    elastic Hertz law (sigma = 0) and the linear spring without damping, capped at mu F_n,
    integrated to separation by scipy: disk A's ``(vx, vy, w)`` and the tangential
    restitution ``e_t = -v_t' / v_t`` of the surface slip at the separation normal.

    The spring is the scalar ``s`` along t (the continuous form of turning the stored vector
    into the new tangent). Stick: ``ds/dt = v_t``. Slip, where ``|k s| = mu F_n`` and sticking
    would pass the cap (``k sign(s) v_t > mu dF_n/dt``): s follows the cap,
    ``ds/dt = sign(s) mu (dF_n/dt) / k``.
    """
    from scipy.integrate import solve_ivp

    inertia = 0.5 * M * R * R

    def geom(y: np.ndarray) -> tuple[float, ...]:
        dx, dy = y[0] - y[2], y[1] - y[3]
        d = math.hypot(dx, dy)
        nx, ny = dx / d, dy / d
        lever = d / (2 * R)
        vx, vy = y[4] - y[6], y[5] - y[7]
        slip = -vx * ny + vy * nx - lever * R * (y[8] + y[9])
        return nx, ny, 2 * R - d, lever, vx * nx + vy * ny, slip

    def rhs(t: float, y: np.ndarray) -> list[float]:
        nx, ny, delta, lever, vnn, slip = geom(y)
        delta = max(delta, 0.0)
        fn = KAPPA * delta**1.5
        s = y[10]
        ft = min(max(-k_t * s, -mu * fn), mu * fn)
        dfn = -1.5 * KAPPA * math.sqrt(delta) * vnn
        if abs(k_t * s) < mu * fn or k_t * math.copysign(1.0, s) * slip <= mu * dfn:
            ds = slip
        else:
            ds = math.copysign(1.0, s) * mu * dfn / k_t
        fx, fy = fn * nx - ft * ny, fn * ny + ft * nx
        tq = -R * lever * ft
        return [y[4], y[5], y[6], y[7], fx / M, fy / M, -fx / M, -fy / M, tq / inertia,
                tq / inertia, ds]  # fmt: skip

    def apart(t: float, y: np.ndarray) -> float:
        return geom(y)[2]

    apart.terminal = True  # type: ignore[attr-defined]
    apart.direction = -1  # type: ignore[attr-defined]
    y0 = [-R, 0.0, R, 0.0, vn / 2, vt / 2, -vn / 2, -vt / 2, 0.0, 0.0, 0.0]
    sol = solve_ivp(rhs, (0.0, 0.01), y0, method="DOP853", rtol=1e-11, atol=1e-14,
                    events=apart, max_step=1e-6)  # fmt: skip
    y = sol.y[:, -1]
    return np.array([y[4], y[5], y[8]]), -geom(y)[5] / vt


def _oblique_engine(vn: float, vt: float, mu: float, frac: float) -> np.ndarray:
    """The same collision in the engine, from touching, dt = t_c / frac: A's (vx, vy, w)."""
    from graindrag.physics import hertz_contact_time

    st = GrainState.from_arrays(
        np.array([-R, R]), np.zeros(2), np.full(2, R), np.full(2, M),
        vx=np.array([vn / 2, -vn / 2]), vy=np.array([vt / 2, -vt / 2]),
    )  # fmt: skip
    t_c = hertz_contact_time(M / 2, KAPPA, vn)
    contact = Contact(sigma=0.0, mu_grain=mu, tangential="spring", gamma_t_ratio=0.0)
    sim = Simulation(st, dt=t_c / frac, contact=contact, gravity=0.0,
                     numerics=Numerics(threads=1), dt_speed=vn)  # fmt: skip
    sim.run(int(2 * frac))
    d = sim.state.ordered().dyn
    return np.array([d[VX, 0], d[VY, 0], d[W, 0]])


@pytest.mark.parametrize(
    ("vt", "mu", "e_t"),
    [(0.05, 0.5, -0.630), (0.2, 0.3, -0.867), (0.5, 0.1, 0.434)],  # slips at first / sticks /
    # slides
)
def test_oblique_impact_matches_the_ode(vt: float, mu: float, e_t: float) -> None:
    vn = 0.5
    ode, e_ode = _oblique_ode(vn, vt, mu, _k_t())
    eng = _oblique_engine(vn, vt, mu, 1000.0)
    # the spring law's tangential restitution: negative (the slip reverses) when the spring
    # holds the contact, which Coulomb friction cannot do (its e_t >= 0); the ODE's values
    assert e_ode == pytest.approx(e_t, abs=1e-3)
    # the engine converges to the ODE as dt -> 0 (measured errors 1e-3, 2e-4, 3e-5 at
    # t_c/200, /400, /1000 in the sticking case, where the slip phase at first touch lasts
    # t_c/225); 3e-4 of the speed scale at t_c/1000
    scale = np.array([vn, vn, vn / R])
    assert np.all(np.abs(eng - ode) < 3e-4 * scale), (eng, ode)


# ------------------------------------------------------------------ a contact that turns
def _turn(slip: float, steps: int = 90) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A contact whose normal turns by 90 degrees in ``steps`` steps with a constant surface
    slip ``slip`` along the current tangent, the stored spring as the engine stores it (a
    2-vector, turned into each new tangent): the forces, limits and stored vectors."""
    from graindrag.kernels.contact import _along, spring_step

    fn, sq, dt, k_t, mu = 0.05, 3e-3, 1e-5, 500.0, 0.3
    hx = hy = 0.0
    fts, normals, stored = [], [], []
    for k in range(steps + 1):
        a = 0.5 * math.pi * k / steps
        nx, ny = math.cos(a), math.sin(a)
        tx, ty = -ny, nx
        s = _along(hx, hy, tx, ty)
        ft, s = spring_step(fn, sq, slip, s, sq, dt, k_t, 0.0, 0.0, 0.07, mu)
        hx, hy = s * tx, s * ty
        fts.append(ft)
        normals.append((nx, ny))
        stored.append((hx, hy))
    return np.array(fts), np.array(normals), np.array(stored)


def test_a_sliding_contact_that_turns_keeps_the_coulomb_limit_and_projects_its_spring() -> None:
    fts, normals, stored = _turn(slip=0.5)  # k_t slip dt = mu F_n / 6: slides from step 6
    limit = 0.3 * 0.05
    assert np.all(np.abs(fts) <= limit * (1 + 1e-12))
    assert np.abs(fts[10:]) == pytest.approx(limit, rel=1e-12)  # sliding: exactly mu F_n
    # the stored spring lies in the tangent plane of each step (normal part at round-off)
    assert np.abs(np.einsum("ij,ij->i", normals, stored)).max() < 1e-15 * 1e-4
    # and at the end along the final tangent t = (-1, 0): the displacement is along the
    # slip, mu F_n / k_t long, and its force opposes the slip
    assert stored[-1] == pytest.approx([-limit / 500.0, 0.0], abs=1e-18)
    assert fts[-1] == pytest.approx(-limit, rel=1e-12)


def test_a_stuck_contact_that_turns_carries_its_spring_round() -> None:
    """No slip: the spring turns with the contact, its length kept (as LAMMPS rescales)."""
    from graindrag.kernels.contact import _along, spring_step

    s = 1e-6
    hx, hy = 0.0, s  # along the tangent of the normal (1, 0)
    for k in range(1, 91):
        a = 0.5 * math.pi * k / 90
        tx, ty = -math.sin(a), math.cos(a)
        sk = _along(hx, hy, tx, ty)
        ft, sk = spring_step(1.0, 3e-3, 0.0, sk, 3e-3, 1e-5, 500.0, 0.0, 0.0, 0.07, 0.3)
        hx, hy = sk * tx, sk * ty
        assert ft == pytest.approx(-500.0 * s, rel=1e-12)
    assert (hx, hy) == pytest.approx((-s, 0.0), abs=1e-18)  # turned by 90 degrees


# ------------------------------------------------------------------ history across rebuilds
_BED_CONTACT = {"tangential": "spring", "rolling": "sds", "mu_r": 0.05, "mu_grain": 0.4}


def _bed_sim(state: GrainState, width: float, skin: float, at: tuple[float, float],
             threads: int = 1) -> Simulation:  # fmt: skip
    """A box of grains with a circular intruder moving through it at 0.3 m/s."""
    return Simulation(
        state, dt=DT, contact=Contact(**_BED_CONTACT), width=width,
        intruder=shapes.circle(0.01), intruder_position=at, intruder_velocity=(0.3, 0.0),
        numerics=Numerics(threads=threads, skin=skin),
    )  # fmt: skip


@pytest.fixture(scope="module")
def falling_bed() -> tuple[Simulation, float]:
    """~290 grains of both species released from a loose lattice, 3000 steps later (47 ms):
    still settling, with ~250 grain contacts carrying history, walls and the intruder."""
    g = Grains()
    rng = np.random.default_rng(5)
    nx, ny = 20, 15
    a = 1.1 * g.diameters[1]
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = (i.ravel() + 0.5 + 0.5 * (j.ravel() % 2)) * a + rng.uniform(-0.05, 0.05, nx * ny) * a
    y = (0.5 + j.ravel() * math.sqrt(3) / 2) * a
    large = rng.random(nx * ny) < 0.5
    r = np.where(large, 0.5 * g.diameters[1], 0.5 * g.diameters[0])
    m = np.where(large, g.masses[1], g.masses[0])
    keep = np.hypot(x - 0.02, y - 0.03) > r + 0.0052
    st = GrainState.from_arrays(x[keep], y[keep], r[keep], m[keep],
                                vx=rng.normal(0, 0.05, keep.sum()))  # fmt: skip
    width = (nx + 1) * a
    sim = _bed_sim(st, width, 3e-4, (0.02, 0.03))
    sim.run(3000)
    assert sim.hoff[-1] > 200 and np.count_nonzero(sim.bhist[:, 2::N_HIST]) > 10
    return sim, width


def _branch(base: Simulation, width: float, skin: float, history: bool = True) -> Simulation:
    sim = _bed_sim(base.state.copy(), width, skin, base.intruder_position)
    if history:
        for name in ("hkey", "hval", "hoff", "bhist"):
            setattr(sim, name, getattr(base, name).copy())
    return sim


def test_history_survives_rebuilds_and_resorts(falling_bed: tuple[Simulation, float]) -> None:
    base, width = falling_bed
    runs = {}
    for skin in (2e-4, 8e-4):
        sim = _branch(base, width, skin)
        sim.run(300)
        order = np.argsort(sim.state.ids)
        runs[skin] = (sim.rebuilds, sim.state.dyn[:, order], sim.frc[:, order])
    (r_a, dyn_a, f_a), (r_b, dyn_b, f_b) = runs[2e-4], runs[8e-4]
    assert r_a >= 3 * r_b >= 6  # measured 24 and 6 rebuilds (re-sorts) in 300 steps
    # the lists differ, so the pair sums are added in another order: round-off only,
    # measured 5e-14 N = 1e-12 of the largest force (the paper's law on the same bed: 1e-14
    # N); 1e-10 of it leaves room for the growth of round-off over the 300 steps
    scale = np.abs(f_a[:2]).max()
    assert np.abs(f_a - f_b).max() < 1e-10 * scale
    assert np.abs(dyn_a[:2] - dyn_b[:2]).max() < 1e-12  # m (measured 2e-17)
    # the test can fail: the same run with its history dropped moves the forces by ~scale
    lost = _branch(base, width, 8e-4, history=False)
    lost.run(300)
    order = np.argsort(lost.state.ids)
    assert np.abs(lost.frc[:, order] - f_b).max() > 0.01 * scale


def test_resume_from_a_checkpoint_is_bitwise(
    falling_bed: tuple[Simulation, float], tmp_path: object
) -> None:
    from pathlib import Path

    from graindrag.checkpoint import load_checkpoint, save_checkpoint

    base, width = falling_bed
    first = _branch(base, width, 3e-4)
    first.run(150)
    path = save_checkpoint(Path(str(tmp_path)) / "run.ckpt", {"sim": first.get_state()})
    first.run(250)
    again = _bed_sim(base.state.copy(), width, 3e-4, base.intruder_position)
    again.set_state(load_checkpoint(path)["sim"])
    for steps in (100, 1, 149):  # and however the rest is split into calls
        again.run(steps)
    assert again.step == first.step == 400
    for name in ("dyn", "prop", "ids"):
        assert np.array_equal(getattr(again.state, name), getattr(first.state, name)), name
    for name in ("frc", "ist", "hkey", "hval", "hoff", "bhist"):
        assert np.array_equal(getattr(again, name), getattr(first, name)), name
    assert first.hoff[-1] > 200


def test_the_force_that_starts_a_run_is_that_of_the_stored_spring() -> None:
    """The evaluation that starts a run gives -k_t xi - gamma_t v_t of the stored spring xi
    (LAMMPS' setup), without the step's increment v_t dt, and leaves xi as it was.

    A grain pressed into the floor (overlap 2e-5 m, no gravity) slides at 1 cm/s with a
    stored spring of 1e-6 m; mu = 10 keeps the contact below its Coulomb limit. The increment
    it must not take, k_t v_t dt = 3.5e-5 N, is 4.6 times the expected force, so 1e-12 of
    it (round-off of a few products) separates the two readings.
    """
    from graindrag.kernels.contact import GRAIN_WALL, K_T0, SIGMA, XGAMMA_T
    from graindrag.kernels.layout import FX, FY
    from graindrag.kernels.spring import B_FLOOR

    delta, vx, s0 = 2e-5, 0.01, 1e-6
    st = GrainState.from_arrays(np.array([0.05]), np.array([R - delta]), np.array([R]),
                                np.array([M]))  # fmt: skip
    st.dyn[VX] = vx
    sim = Simulation(st, dt=DT, contact=Contact(tangential="spring", mu_wall=10.0), gravity=0.0,
                     width=0.1, numerics=Numerics(threads=1))  # fmt: skip
    # floor: n = (0, 1), t = z x n = (-1, 0); a spring of +s0 along t is the vector (-s0, 0)
    base = B_FLOOR * N_HIST
    sim.bhist[0, base + H_SX] = -s0
    saved = sim.bhist.copy()
    sim.contact_numbers()  # builds the lists and evaluates the forces of the state
    cp = sim.cp[GRAIN_WALL]
    vt = -vx  # v . t
    ft = -cp[K_T0] * s0 - cp[XGAMMA_T] * cp[SIGMA] * math.sqrt(delta) * vt
    assert sim.frc[FX, 0] == pytest.approx(-ft, rel=1e-12)
    assert sim.frc[FY, 0] == pytest.approx(KAPPA * delta**1.5, rel=1e-12)  # v_n = 0
    assert np.array_equal(sim.bhist, saved)


# ------------------------------------------------------------------ options and refusals
def test_friction_stays_the_former_name_of_tangential() -> None:
    assert Contact().law == "coulomb"
    assert Contact(friction="regularized").law == "regularized"
    assert Contact(tangential="spring").law == "spring"
    assert Contact(friction="coulomb", tangential="coulomb").law == "coulomb"
    with pytest.raises(ValueError, match="contact.friction='regularized' and contact.tangential"):
        Contact(friction="regularized", tangential="spring")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"mu_r": 0.1}, "contact.mu_r needs rolling resistance"),
        ({"tangential": "spring", "k_r": 100.0}, "contact.k_r needs rolling resistance"),
        ({"rolling": "sds", "mu_r": 0.1}, "needs contact.tangential='spring'"),
        ({"tangential": "spring", "rolling": "sds"}, "needs contact.mu_r"),
        ({"tangential": "spring", "rolling": "constant", "mu_r": 0.1, "k_r": 1.0}, "sds"),
        ({"k_t": 100.0}, "contact.k_t applies to tangential='spring'"),
        ({"k_t_model": "mindlin"}, "contact.k_t_model belongs to tangential='spring'"),
        ({"friction": "regularized", "gamma_t_ratio": 2.0}, "contact.gamma_t_ratio belongs"),
        ({"tangential": "spring", "k_t_model": "mindlin", "k_t": 100.0}, "k_t_model='linear'"),
        ({"tangential": "spring", "k_t": -1.0}, "k_t"),
        ({"tangential": "spring", "poisson": 0.5}, "poisson"),
        ({"tangential": "spring", "rolling": "sds", "mu_r": -0.1}, "mu_r"),
    ],
)
def test_bad_spring_options_are_refused(options: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        Contact(**options)  # type: ignore[arg-type]


def test_a_spring_too_stiff_for_the_step_is_refused() -> None:
    st = GrainState.from_arrays(np.array([0.01]), np.array([0.01]), np.array([R]), np.array([M]))
    limit = M / (6 * DT * DT)  # sqrt(6 k_t / m) dt < 1
    Simulation(st.copy(), dt=DT, contact=Contact(tangential="spring", k_t=0.9 * limit))
    with pytest.raises(ValueError, match=r"contact.k_t=.* is too stiff for dt"):
        Simulation(st.copy(), dt=DT, contact=Contact(tangential="spring", k_t=1.1 * limit))


def test_the_frozen_far_field_and_the_gpu_refuse_the_spring() -> None:
    from graindrag import backend
    from graindrag.config import RunConfig

    st = GrainState.from_arrays(np.array([0.01]), np.array([0.01]), np.array([R]), np.array([M]))
    with pytest.raises(ValueError, match="not available with numerics.far_field='frozen'"):
        Simulation(st, dt=DT, contact=Contact(tangential="spring"),
                   numerics=Numerics(far_field="frozen"))  # fmt: skip
    with pytest.raises(ValueError, match="not available with numerics.far_field='frozen'"):
        RunConfig.model_validate(
            {"contact": {"tangential": "spring"}, "numerics": {"far_field": "frozen"}}
        )
    # the GPU refuses before looking for a GPU, in the configuration and in the engine lookup
    spring = {"tangential": "spring", "rolling": "constant", "mu_r": 0.1}
    with pytest.raises(ValueError, match="not available with numerics.backend='cuda'"):
        RunConfig.model_validate({"contact": spring, "numerics": {"backend": "cuda"}})
    with pytest.raises(ValueError, match="not available with numerics.backend='cuda'"):
        backend.engine_for(Numerics(backend="cuda"), Contact(**spring))  # type: ignore[arg-type]
    assert backend.refused_contact("cuda", Contact()) is None
    assert backend.refused_contact("cpu", Contact(**spring)) is None  # type: ignore[arg-type]


# ------------------------------------------------------------------ a pile's slope
def _dam_break(contact: Contact, seed: int) -> tuple[list[float], list[float]]:
    """A block of 440 grains (20 x 22 rows) against the left wall, released on a floor
    that runs 30 cm: its free surface's slope angle and its height every 0.1 s to 1 s.

    The slope is the fit of the surface (highest grain top per 4 mm column, grains in
    contact only) between 20% and 80% of the pile's height: the angle at which the part
    that failed came to rest, a 2D repose angle (Lajeunesse et al. 2004 for the set-up).
    """
    g = Grains()
    rng = np.random.default_rng(seed)
    a = 1.02 * g.diameters[1]
    i, j = np.meshgrid(np.arange(20), np.arange(22))
    x = (i.ravel() + 0.5 + 0.5 * (j.ravel() % 2)) * a + rng.uniform(-0.02, 0.02, i.size) * a
    y = (0.5 + j.ravel() * math.sqrt(3) / 2) * a
    large = rng.random(i.size) < 0.5
    r = np.where(large, 0.5 * g.diameters[1], 0.5 * g.diameters[0])
    m = np.where(large, g.masses[1], g.masses[0])
    sim = Simulation(GrainState.from_arrays(x, y, r, m), dt=DT, contact=contact, width=0.3,
                     numerics=Numerics(threads=1))  # fmt: skip
    angles, heights = [], []
    for _ in range(10):
        sim.run(round(0.1 / DT))
        touching = sim.contact_numbers() > 0
        xs = sim.state.dyn[X][touching]
        top = (sim.state.dyn[Y] + sim.state.radius)[touching]
        col = np.floor(xs / 0.004)
        cx = np.array([xs[col == c].mean() for c in np.unique(col)])
        ch = np.array([top[col == c].max() for c in np.unique(col)])
        h = ch.max()
        flank = (ch > 0.2 * h) & (ch < 0.8 * h)
        angles.append(abs(math.degrees(math.atan(np.polyfit(cx[flank], ch[flank], 1)[0]))))
        heights.append(h)
    return angles, heights


@pytest.mark.slow  # 6 runs of 440 grains over 1 s: ~12 s on a quiet core
def test_pile_with_spring_and_rolling_resistance_stands_steeper_than_coulomb() -> None:
    # grains with mu = 0.5 (walls too) and 7x the paper's damping (sigma = 0.5), so that the
    # block does not splash; the same three beds under both laws
    common = {"sigma": 0.5, "mu_grain": 0.5, "mu_wall": 0.5}
    coulomb = [_dam_break(Contact(**common), seed) for seed in (3, 4, 5)]
    spring = [_dam_break(Contact(**common, tangential="spring", rolling="sds", mu_r=0.1), seed)
              for seed in (3, 4, 5)]  # fmt: skip
    a_coulomb = np.mean([a[-1] for a, _ in coulomb])
    a_spring = np.mean([a[-1] for a, _ in spring])
    # measured: 8.3, 7.4, 7.1 degrees (Coulomb, still creeping) and 17.1, 14.6, 15.7 degrees
    # (spring + sds); the tolerances are about twice the spread over the seeds
    assert a_coulomb == pytest.approx(7.6, abs=2.0)
    assert a_spring == pytest.approx(15.8, abs=2.5)
    assert a_spring > a_coulomb + 5.0
    # the spring pile has come to rest (no change of its surface over the last 0.3 s), the
    # Coulomb one still creeps down (its height falls by ~1 mm from 0.7 s to 1 s)
    for angles, heights in spring:
        assert heights[-1] == pytest.approx(heights[-4], abs=1e-4)
        assert angles[-1] == pytest.approx(angles[-4], abs=0.5)
    assert np.mean([h[-4] - h[-1] for _, h in coulomb]) > 5e-4


def test_two_threads_give_the_same_forces(falling_bed: tuple[Simulation, float]) -> None:
    """The chunked parallel pair loop (halo buffers) with the spring: round-off only."""
    from graindrag.simulation import available_threads

    if available_threads() < 2:
        pytest.skip("needs NUMBA_NUM_THREADS >= 2")
    base, width = falling_bed
    runs = []
    for threads in (1, 2):
        sim = _bed_sim(base.state.copy(), width, 3e-4, base.intruder_position, threads)
        for name in ("hkey", "hval", "hoff", "bhist"):
            setattr(sim, name, getattr(base, name).copy())
        sim.run(300)
        order = np.argsort(sim.state.ids)
        runs.append(sim.frc[:, order])
    scale = np.abs(runs[0][:2]).max()
    assert np.abs(runs[0] - runs[1]).max() < 1e-10 * scale  # as for the two skins


# ------------------------------------------------------------------ the Mindlin stiffness
def test_mindlin_stiffness_follows_the_contact_radius() -> None:
    """A block at rest on the plane: the spring holds m g sin th at the Mindlin stiffness
    k_t = 2(1-nu)/(2-nu) * 1.5 kappa sqrt(delta0) of its static overlap (nu = 0.3: 0.824)."""
    th, mu = math.radians(20.0), 0.5
    tr = _incline(th, mu, 0.1, spin=False, tangential="spring", k_t_model="mindlin",
                  gamma_t_ratio=50.0)  # fmt: skip
    delta0 = (M * G * math.cos(th) / KAPPA) ** (2.0 / 3.0)
    k_t = 2 * 0.7 / 1.7 * 1.5 * KAPPA * math.sqrt(delta0)
    spring = np.hypot(*tr.sim.bhist[0, B_INTRUDER * N_HIST + H_SX :][:2])
    assert spring == pytest.approx(M * G * math.sin(th) / k_t, rel=2e-3)  # delta at rest: 1e-3
    late = tr.s[tr.t > 0.08]
    assert np.ptp(late) < 0.01 * spring


def test_mindlin_spring_shrinks_with_the_contact_radius_on_unloading() -> None:
    from graindrag.kernels.contact import spring_step

    # no slip, no damping: loading keeps the spring, unloading scales it by a / a_prev
    ft, s = spring_step(1.0, 2e-3, 0.0, 1e-6, 1e-3, 1e-5, 0.0, 1e4, 0.0, 0.07, 0.5)
    assert s == 1e-6 and ft == pytest.approx(-1e4 * 2e-3 * 1e-6, rel=1e-15)
    ft, s = spring_step(1.0, 1e-3, 0.0, 1e-6, 2e-3, 1e-5, 0.0, 1e4, 0.0, 0.07, 0.5)
    assert s == pytest.approx(0.5e-6, rel=1e-15)
    assert ft == pytest.approx(-1e4 * 1e-3 * 0.5e-6, rel=1e-15)  # F ~ a^2 on unloading
