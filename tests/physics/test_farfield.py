"""The frozen far field (numerics.far_field = "frozen", kernels/farfield.py).

A frozen grain must act on moving grains exactly as a grain held in place, wake before it
would have moved (hit, undermined, approached by the intruder), let a pile collapse as the
live run does, leave a drag run's averages unchanged within errors, and keep checkpoints and
split runs bitwise.
"""

from __future__ import annotations

import numpy as np
import pytest

from graindrag.config import Numerics, RunConfig
from graindrag.experiment import DragExperiment
from graindrag.kernels import engine
from graindrag.kernels.layout import (
    FZ_FLAG,
    FZ_RX,
    FZ_RY,
    FZ_S,
    INV_I,
    INV_M,
    N_FZ,
    S_FREEZES,
    S_WAKES,
    VX,
    X,
    Y,
)
from graindrag.simulation import Simulation
from graindrag.state import GrainState

R = 1.5e-3
M = 34.9e-6
DT = 5e-6


def _numerics(**kw) -> Numerics:
    base = dict(threads=1, far_field="frozen", freeze_interval=2e-4, frozen_radius=0.02)
    base.update(kw)
    return Numerics(**base)


def _two_grains() -> GrainState:
    """Grain 0 flies at 0.5 m/s along +x at grain 1, which rests 1 mm ahead of contact."""
    x = np.array([0.100, 0.100 + 2 * R + 1e-3])
    y = np.array([0.050, 0.050 + 0.4 * R])  # off-centre: friction and spin take part
    return GrainState.from_arrays(x, y, np.full(2, R), np.full(2, M), np.array([0.5, 0.0]))


def _freeze_by_hand(sim: Simulation, index_of_id: int, scale: float) -> None:
    """Mark one grain frozen with reference force 0 and load scale ``scale`` (then re-list)."""
    k = int(np.flatnonzero(sim.state.ids == index_of_id)[0])
    sim.fz[k, FZ_FLAG] = 1.0
    sim.fz[k, FZ_RX] = 0.0
    sim.fz[k, FZ_RY] = 0.0
    sim.fz[k, FZ_S] = scale
    sim.state.dyn[2:, k] = 0.0
    sim.invalidate()


def test_frozen_grain_acts_as_a_grain_held_in_place() -> None:
    """The flying grain's trajectory off a frozen grain equals its trajectory off the same
    grain given infinite mass and inertia in the live engine (gravity off), to round-off;
    the reaction summed on the frozen grain is the third-law opposite of the force on it."""
    live = Simulation(_two_grains(), dt=DT, gravity=0.0, numerics=Numerics(threads=1))
    held = int(np.flatnonzero(live.state.ids == 1)[0])
    live.state.prop[INV_M, held] = 0.0
    live.state.prop[INV_I, held] = 0.0
    frozen = Simulation(_two_grains(), dt=DT, gravity=0.0, numerics=_numerics(wake_fraction=10.0))
    _freeze_by_hand(frozen, 1, scale=1e6)  # never wakes: a 1e7 N departure is needed
    touched = False
    for _ in range(200):
        live.run(5)
        frozen.run(5)
        a = live.state.ordered().dyn[:, 0]
        b = frozen.state.ordered().dyn[:, 0]
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)
        k = int(np.flatnonzero(frozen.state.ids == 1)[0])
        j = int(np.flatnonzero(frozen.state.ids == 0)[0])
        if abs(frozen.frc[0, j]) > 0:
            touched = True
            np.testing.assert_allclose(frozen.frc[:2, k], -frozen.frc[:2, j], rtol=1e-12)
    assert touched, "the grains never met: the test set-up is wrong"
    ordered = frozen.state.ordered()
    assert ordered.dyn[X, 1] == _two_grains().dyn[X, 1]  # the frozen grain did not move
    assert ordered.dyn[VX, 0] < 0.0  # the flying grain bounced back


def test_grain_hit_by_a_fast_grain_wakes_within_a_step() -> None:
    """A grain that froze at rest on the floor wakes in the very step a 1 m/s grain first
    touches it."""
    width = 0.2
    x = np.array([0.05, 0.10])
    y = np.array([R, R])
    st = GrainState.from_arrays(x, y, np.full(2, R), np.full(2, M))
    sim = Simulation(st, dt=DT, gravity=9.81, width=width, numerics=_numerics())
    sim.run(400)  # both at rest on the floor: both freeze at the second check
    assert sim.frozen_mask().all()
    # throw grain 0 at grain 1: an outside change, then every frozen grain is rechecked
    k0 = int(np.flatnonzero(sim.state.ids == 0)[0])
    sim.fz[k0, FZ_FLAG] = 0.0
    sim.state.dyn[VX, k0] = 1.0
    sim.invalidate()
    for _ in range(20000):
        sim.run(1)
        o = sim.state.ordered()
        gap = o.dyn[X, 1] - o.dyn[X, 0] - 2 * R
        k1 = int(np.flatnonzero(sim.state.ids == 1)[0])
        if gap < 0.0:
            assert not sim.frozen_mask()[k1], "touched but still frozen"
            break
        assert sim.frozen_mask()[k1], "woke before any contact"
    else:
        pytest.fail("the grains never met")


def _pile(seed: int, n: int, width: float) -> GrainState:
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    cols = int(width / (2.2 * 1.7e-3))
    r = np.where(rng.random(n) < 0.5, 1.5e-3, 1.7e-3)
    m = np.where(r < 1.6e-3, 34.9e-6, 50.8e-6)
    x = (k % cols + 0.5) * width / cols + rng.uniform(-2e-4, 2e-4, n)
    y = 2e-3 + (k // cols) * 3.6e-3
    return GrainState.from_arrays(x, y, r, m)


def _settled_pile() -> tuple[GrainState, float]:
    width = 0.03
    sim = Simulation(_pile(5, 120, width), dt=DT, gravity=9.81, width=width,
                     numerics=Numerics(threads=1))  # fmt: skip
    sim.run(60000)  # 0.3 s: at rest
    return sim.state.copy(), width


def _collapse(state: GrainState, width: float, numerics: Numerics) -> tuple[float, float, float]:
    """Run 0.05 s, then move the right wall out to 4x: (frozen fraction before, runout,
    centre-of-mass height) after 0.3 s of collapse."""
    sim = Simulation(state.copy(), dt=DT, gravity=9.81, width=width, numerics=numerics)
    sim.run(10000)
    frozen_before = float(sim.frozen_mask().mean())
    sim.width = 4 * width
    sim.par[engine.PAR_WIDTH] = 4 * width
    sim.invalidate()
    sim.run(60000)
    o = sim.state.ordered()
    return frozen_before, float(o.dyn[X].max()), float(np.average(o.dyn[Y], weights=o.mass))


@pytest.mark.slow
def test_pile_collapses_as_in_the_live_run() -> None:
    """A settled pile, 99% frozen, collapses when its side wall is moved out: the frozen grains
    at the wall lose their held wall force and wake, the rest are undermined in turn. After
    0.3 s the runout (both reach the moved wall) agrees within 5% and the centre-of-mass
    height within 15% of the live run (measured: the live run against itself with one grain
    moved by 1e-9 m ends 7% apart in height; the frozen run at wake_fraction 0.25 is within
    10%, while at 0.5 a tenth of the heap stays frozen and the height is 2x)."""
    state, width = _settled_pile()
    _, run_live, h_live = _collapse(state, width, Numerics(threads=1))
    frozen, run_frozen, h_frozen = _collapse(state, width, _numerics(freeze_speed=0.01))
    assert frozen > 0.9, f"only {frozen:.2f} of the pile froze: the test does not test waking"
    assert run_live > 3 * width  # it did collapse
    assert run_frozen == pytest.approx(run_live, rel=0.05)
    assert h_frozen == pytest.approx(h_live, rel=0.15)


def _small_drag(far_field: str, travel: float = 0.12) -> dict:
    cfg = RunConfig.model_validate(
        {
            "bed": {"grains": 1500, "seed": 3},
            "container": {"width": 0.25},
            "drag": {"speed": 0.5, "depth": 0.03, "travel": travel},
            "measure": {"snapshots": 0, "block_count": 8},
            "numerics": {"threads": 1, "far_field": far_field, "frozen_radius": 0.05},
        }
    )
    return DragExperiment(cfg).run().summary


@pytest.mark.slow
def test_small_drag_frozen_agrees_with_live() -> None:
    """On a 25 cm, 1,500-grain bed the frozen far field (a tenth of the bed frozen on average)
    leaves drag, lift and contacts within 2.5 combined standard errors of the live run."""
    live = _small_drag("live")
    frozen = _small_drag("frozen")
    assert frozen["moving_fraction_mean"] < 0.95  # measured 0.91: freezing did happen
    for name in ("drag", "lift", "contacts"):
        a, sa = live[f"{name}_mean"], live[f"{name}_sem"]
        b, sb = frozen[f"{name}_mean"], frozen[f"{name}_sem"]
        assert abs(a - b) <= 2.5 * np.hypot(sa, sb), (name, a, sa, b, sb)


def _frozen_bed_sim() -> Simulation:
    state, width = _settled_pile()
    v = state.dyn[VX].copy()
    v[:10] += 0.3  # a few grains set moving
    state.dyn[VX] = v
    return Simulation(state, dt=DT, gravity=9.81, width=width, numerics=_numerics())


def test_split_runs_and_checkpoints_are_bitwise() -> None:
    """With freezing and waking going on, 1 call of 3000 steps equals calls of 1, 777, 222
    and 2000 steps, and a get_state/set_state restore in the middle, bit for bit."""
    one = _frozen_bed_sim()
    one.run(3000)
    split = _frozen_bed_sim()
    for k in (1, 777, 222):
        split.run(k)
    saved = split.get_state()
    resumed = _frozen_bed_sim()
    resumed.set_state(saved)
    resumed.run(2000)
    assert one.stats[S_WAKES] > 0 or one.stats[S_FREEZES] > 0  # freezes or wakes happened
    assert np.array_equal(one.state.dyn, resumed.state.dyn)
    assert np.array_equal(one.fz, resumed.fz)
    assert np.array_equal(one.stats, resumed.stats)
    assert resumed.fz.shape[1] == N_FZ


def test_step_guard_uses_the_step_rule_speed() -> None:
    """A drag at 3 m/s takes t_c at 6 m/s for its step and for the guard (issue 10: they
    disagreed): a step valid at 1 m/s but above t_c(6 m/s)/10 is refused."""
    from graindrag.experiment import dt_speed
    from graindrag.physics import hertz_contact_time

    cfg = RunConfig.model_validate({"drag": {"speed": 3.0}})
    assert dt_speed(cfg) == 6.0
    t_c6 = hertz_contact_time(0.5 * M, 1.04e5, 6.0)
    state = _two_grains()
    Simulation(state, dt=t_c6 / 10.5, dt_speed=6.0)  # accepted
    with pytest.raises(ValueError, match="t_c/10"):
        Simulation(state, dt=t_c6 / 9.5, dt_speed=6.0)
    Simulation(state, dt=t_c6 / 9.5)  # at the bare 1 m/s default it passes
