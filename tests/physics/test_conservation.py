"""Conservation laws of the conservative model (sigma = mu = 0), second-order accuracy of the
velocity Verlet integrator, and run-to-run determinism."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from graindrag.config import Contact, Grains, Numerics
from graindrag.kernels.layout import VX, VY, X, Y
from graindrag.simulation import Simulation, auto_dt, available_threads
from graindrag.state import GrainState

KAPPA = Contact().kappa
R_S, R_L = (0.5 * d for d in Grains().diameters)
M_S, M_L = Grains().masses
CONSERVATIVE = Contact(sigma=0.0, mu_grain=0.0)

# Gas: every grain starts at 0.5 m/s (random direction, zero total momentum, so speeds stay
# <~ 0.52 m/s); two grains meet at most at ~1 m/s, and dt is set for twice that, 2 m/s.
GAS_SPEED = 0.5
GAS_DT_SPEED = 2.0
GAS_STEPS = 10_000

needs_two_threads = pytest.mark.skipif(
    available_threads() < 2, reason="needs Numba configured with >= 2 threads"
)


def _gas_state(gas: Callable[..., tuple]) -> GrainState:
    rng = np.random.default_rng(2)
    x, y, r, m, _side = gas(200, 0.4, rng)
    angle = rng.uniform(0.0, 2.0 * np.pi, x.size)
    vx = GAS_SPEED * np.cos(angle)
    vy = GAS_SPEED * np.sin(angle)
    vx -= np.sum(m * vx) / m.sum()
    vy -= np.sum(m * vy) / m.sum()
    return GrainState.from_arrays(x, y, r, m, vx, vy)


@dataclass
class GasRun:
    dt: float
    e0: float
    max_de: float  # max |E - E0| over the run, sampled every step
    max_dp: float  # max |P - P0| (either component)
    p_scale: float  # sum |m v| at the start
    rebuilds: int
    collided: float  # fraction of grains whose velocity changed by > 1 mm/s
    mean_contacts: float  # grain-grain contacts, sampled every 100 steps


def _run_gas(state: GrainState, dt_fraction: float, steps: int) -> GasRun:
    dt = auto_dt(M_S, KAPPA, GAS_DT_SPEED, dt_fraction)
    sim = Simulation(
        state.copy(),
        dt=dt,
        contact=CONSERVATIVE,
        gravity=0.0,
        numerics=Numerics(threads=1, dt_speed=GAS_DT_SPEED),
    )
    e0 = sim.total_energy()
    p0 = sim.state.momentum()
    v0 = state.dyn[[VX, VY]]
    p_scale = float(np.sum(state.mass * np.hypot(*v0)))
    worst = {"de": 0.0, "dp": 0.0}
    contacts: list[int] = []
    sample = max(1, steps // 100)

    def observe(s: Simulation) -> None:
        worst["de"] = max(worst["de"], abs(s.total_energy() - e0))
        worst["dp"] = max(worst["dp"], float(np.abs(s.state.momentum() - p0).max()))
        if s.step % sample == 0:
            contacts.append(int(s.contact_numbers().sum() // 2))

    sim.attach(observe, every=1)
    sim.run(steps)
    v1 = sim.state.ordered().dyn[[VX, VY]]
    return GasRun(
        dt=dt,
        e0=e0,
        max_de=worst["de"],
        max_dp=worst["dp"],
        p_scale=p_scale,
        rebuilds=sim.rebuilds,
        collided=float(np.mean(np.hypot(*(v1 - v0)) > 1e-3)),
        mean_contacts=float(np.mean(contacts)),
    )


@pytest.fixture(scope="module")
def gas_runs(gas: Callable[..., tuple]) -> dict[float, GasRun]:
    """The same gas over the same physical time at dt = t_c/50 and t_c/100."""
    state = _gas_state(gas)
    return {50.0: _run_gas(state, 50.0, GAS_STEPS), 100.0: _run_gas(state, 100.0, 2 * GAS_STEPS)}


def test_gas_collides(gas_runs: dict[float, GasRun]) -> None:
    run = gas_runs[50.0]
    assert run.collided > 0.9  # measured 0.99: nearly every grain collided at least once
    assert run.mean_contacts > 2.0  # measured ~6 simultaneous contacts among 200 grains
    assert run.rebuilds > 100  # measured 541 neighbour-list rebuilds (re-sorts exercised)


def test_gas_momentum_conserved(gas_runs: dict[float, GasRun]) -> None:
    run = gas_runs[50.0]
    # pair forces cancel exactly; only rounding accumulates (measured 2e-16)
    assert run.max_dp < 1e-12 * run.p_scale


def test_gas_energy_conserved(gas_runs: dict[float, GasRun]) -> None:
    run = gas_runs[50.0]
    # measured 2.35e-5 at t_c(2 m/s)/50 (deterministic run); 5e-5, tighter than the 5e-4
    # budget, fails if dt doubles (t_c/25 measured 9.5e-5)
    assert run.max_de / run.e0 < 5e-5


def test_energy_error_is_second_order(gas_runs: dict[float, GasRun]) -> None:
    ratio = gas_runs[50.0].max_de / gas_runs[100.0].max_de
    # velocity Verlet: error ~ dt^2, so halving dt divides it by 4 (measured 4.30)
    assert 3.0 < ratio < 5.5


def _disks_in_columns(
    seed: int,
    n: int,
    columns: int,
    width: float,
    dy: float,
    velocity: tuple[float, float, float],
    spin_sd: float | None,
) -> GrainState:
    """Bidisperse disks in jittered columns above the floor of a box of ``width``.

    ``velocity`` = (sd of vx, mean of vy, sd of vy); spins normal with ``spin_sd`` (None: 0).
    """
    rng = np.random.default_rng(seed)
    large = rng.random(n) < 0.5
    r = np.where(large, R_L, R_S)
    m = np.where(large, M_L, M_S)
    k = np.arange(n)
    x = (k % columns + 0.5) * width / columns + rng.uniform(-3e-4, 3e-4, n)
    y = 2.0e-3 + (k // columns) * dy + rng.uniform(-1e-4, 1e-4, n)
    vx = rng.normal(0, velocity[0], n)
    vy = rng.normal(velocity[1], velocity[2], n)
    if spin_sd is None:
        return GrainState.from_arrays(x, y, r, m, vx, vy)
    return GrainState.from_arrays(x, y, r, m, vx, vy, rng.normal(0, spin_sd, n))


def test_box_with_gravity_conserves_energy() -> None:
    """~100 disks thrown down into the box: Hertz walls and gravity are conservative too."""
    width = 0.04
    st = _disks_in_columns(3, 100, 10, width, 3.6e-3, (0.2, -0.5, 0.2), spin_sd=None)
    sim = Simulation(
        st,
        dt=auto_dt(M_S, KAPPA, 2.0, 50.0),
        contact=CONSERVATIVE,
        gravity=9.81,
        width=width,
        numerics=Numerics(threads=1, dt_speed=2.0),
    )
    e0 = sim.total_energy()
    worst = {"de": 0.0, "wall": 0}

    def observe(s: Simulation) -> None:
        worst["de"] = max(worst["de"], abs(s.total_energy() - e0))
        d, rad = s.state.dyn, s.state.radius
        worst["wall"] += int(np.sum(d[Y] < rad) + np.sum(d[X] < rad) + np.sum(d[X] > width - rad))

    sim.attach(observe, every=1)
    sim.run(4000)
    assert worst["wall"] > 5000  # grain-steps touching a wall (measured ~2e4): walls are hit
    assert sim.state.dyn[Y].min() < R_S  # the floor is reached
    # E0 = KE + m g y (floor reference) ~ 1.4 mJ; measured 4.4e-5. 2.5e-4 (tighter than the
    # 1e-3 budget) still flags a dissipative or mis-integrated wall
    assert worst["de"] / e0 < 2.5e-4


# --------------------------------------------------------------------- determinism
def _box_state() -> GrainState:
    return _disks_in_columns(7, 120, 12, 0.045, 3.5e-3, (0.3, -0.3, 0.3), spin_sd=100.0)


def _run_box(threads: int, steps: int, split: tuple[int, ...] = ()) -> np.ndarray:
    """Full model (damping, Coulomb friction, walls, gravity); final state in id order.

    ``split``: run in calls of these many steps first (observers split runs like this).
    """
    sim = Simulation(
        _box_state(),
        dt=auto_dt(M_S, KAPPA, 2.0, 50.0),
        contact=Contact(),
        gravity=9.81,
        width=0.045,
        numerics=Numerics(threads=threads, dt_speed=2.0),
    )
    for part in split:
        sim.run(part)
    sim.run(steps - sum(split))
    assert sim.rebuilds > 5  # memory re-sorting happened during the run (measured 20)
    return sim.state.ordered().dyn


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=needs_two_threads)])
def test_bitwise_reproducible(threads: int) -> None:
    # short runs: multi-threaded steps slow down badly on an oversubscribed machine
    a = _run_box(threads, 400)
    b = _run_box(threads, 400)
    assert np.array_equal(a, b)  # fixed chunks, fixed summation order: exact


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=needs_two_threads)])
def test_split_runs_are_bitwise_the_same(threads: int) -> None:
    # the fused half kicks must not make a run depend on where it is cut into calls
    whole = _run_box(threads, 400)
    assert np.array_equal(whole, _run_box(threads, 400, split=(1, 37, 100, 2)))


@needs_two_threads
def test_thread_counts_agree_closely() -> None:
    a = _run_box(1, 400)
    b = _run_box(2, 400)
    # chunked sums may differ in the last bits; a short run keeps chaos from amplifying them
    scale = np.abs(a).max(axis=1, keepdims=True)
    assert np.all(np.abs(a - b) <= 1e-9 * scale)
