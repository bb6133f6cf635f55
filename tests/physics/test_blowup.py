"""Blow-up diagnostics and input validation: failures are loud, early and say what happened."""

from __future__ import annotations

import re

import numpy as np
import pytest

from graindrag.config import Contact, Grains, Numerics
from graindrag.physics import hertz_contact_time
from graindrag.simulation import Simulation, SimulationBlowup, auto_dt
from graindrag.state import GrainState

KAPPA = Contact().kappa
R_S = 0.5 * Grains().diameters[0]
M_S = Grains().masses[0]
DT = auto_dt(M_S, KAPPA, 1.0, 50.0)


def _pair(overlap_ratio: float) -> GrainState:
    """Two small grains at rest overlapping by ``overlap_ratio`` radii."""
    return GrainState.from_arrays(
        np.array([0.0, (2.0 - overlap_ratio) * R_S]), np.zeros(2),
        np.full(2, R_S), np.full(2, M_S),
    )  # fmt: skip


def test_initial_overlap_blows_up_at_first_run() -> None:
    sim = Simulation(_pair(0.7), dt=DT, gravity=0.0)  # limit: numerics.max_overlap = 0.6
    with pytest.raises(SimulationBlowup) as err:
        sim.run(10)
    msg = str(err.value)
    for word in ("step", "grain", "overlap"):
        assert word in msg
    assert "step 0" in msg and "0.7" in msg  # caught before any step, with the value
    assert sim.step == 0


def test_overlap_below_limit_runs() -> None:
    """Negative control: 50 % overlap is violent but under the 0.6 limit; it must not raise."""
    sim = Simulation(_pair(0.5), dt=DT, gravity=0.0)
    sim.run(3)
    assert sim.step == 3


def test_blowup_mid_run_names_step_and_original_ids() -> None:
    """Grains 1 and 2 collide at 40 m/s with a dt made for 1 m/s: they interpenetrate.

    Grain 0, far to the right, is sorted last in memory at the first list build, so the
    message is right only if memory indices are mapped back to the original ids.
    """
    dt = 0.99 * hertz_contact_time(0.5 * M_S, KAPPA, 1.0) / 10.0  # just accepted
    speed = 40.0  # below numerics.max_speed = 100 m/s
    x = np.array([0.05, 2.0 * R_S + 20.3 * speed * dt, 0.0])
    st = GrainState.from_arrays(
        x, np.zeros(3), np.full(3, R_S), np.full(3, M_S), vx=np.array([0.0, -speed / 2, speed / 2])
    )
    sim = Simulation(st, dt=dt, gravity=0.0)
    with pytest.raises(SimulationBlowup) as err:
        sim.run(1000)
    msg = str(err.value)
    assert 19 <= sim.step <= 23  # gap closes at step ~20.3, overlap > 0.6 r within 1-2 steps
    assert f"step {sim.step}" in msg
    assert re.search(r"grain [12] overlaps grain [12]\b", msg), msg
    assert "grain 0" not in msg


@pytest.mark.parametrize("max_speed", [10.0, 100.0])
def test_runaway_speed_is_reported(max_speed: float) -> None:
    speed = 1.5 * max_speed
    st = GrainState.from_arrays(
        np.array([0.0]), np.array([0.0]), np.array([R_S]), np.array([M_S]), vx=np.array([speed])
    )
    sim = Simulation(st, dt=DT, gravity=0.0, numerics=Numerics(max_speed=max_speed))
    with pytest.raises(SimulationBlowup) as err:
        sim.run(5)
    msg = str(err.value)
    assert "speed" in msg and f"{speed:.3g}" in msg and "grain 0" in msg
    assert sim.step == 1  # flagged at the end of the first step


def test_speed_below_limit_runs() -> None:
    st = GrainState.from_arrays(
        np.array([0.0]), np.array([0.0]), np.array([R_S]), np.array([M_S]), vx=np.array([9.0])
    )
    sim = Simulation(st, dt=DT, gravity=0.0, numerics=Numerics(max_speed=10.0))
    sim.run(5)
    assert sim.step == 5


def test_dt_above_tenth_of_contact_time_is_refused() -> None:
    t_c = hertz_contact_time(0.5 * M_S, KAPPA, 1.0)  # lightest pair at numerics.dt_speed=1
    st = _pair(0.0)
    Simulation(st.copy(), dt=0.999 * t_c / 10.0, gravity=0.0)  # accepted: just under
    with pytest.raises(ValueError, match="dt"):
        Simulation(st.copy(), dt=1.001 * t_c / 10.0, gravity=0.0)
    # the limit follows numerics.dt_speed: t_c shrinks as v^(-1/5)
    with pytest.raises(ValueError, match="dt"):
        Simulation(st.copy(), dt=0.999 * t_c / 10.0, gravity=0.0, numerics=Numerics(dt_speed=2.0))


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("radius", {"radius": np.array([R_S, -R_S])}),
        ("radius", {"radius": np.array([R_S, 0.0])}),
        ("x", {"x": np.array([0.0, np.nan])}),
        ("y", {"y": np.array([np.inf, 0.0])}),
        ("mass", {"mass": np.array([M_S, 0.0])}),
        ("mass", {"mass": np.array([-M_S, M_S])}),
        ("vx", {"vx": np.array([0.0, np.nan])}),
        ("spin", {"spin": np.array([0.0])}),
    ],
)
def test_bad_state_inputs_name_the_field(field: str, kwargs: dict[str, np.ndarray]) -> None:
    args = {
        "x": np.array([0.0, 0.01]),
        "y": np.zeros(2),
        "radius": np.full(2, R_S),
        "mass": np.full(2, M_S),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        GrainState.from_arrays(**args)


@pytest.mark.parametrize(("x", "y"), [(-1e-4, 0.01), (0.1 + 1e-4, 0.01), (0.05, -1e-4)])
def test_grain_outside_box_is_refused(x: float, y: float) -> None:
    st = GrainState.from_arrays(
        np.array([0.05, x]), np.array([0.01, y]), np.full(2, R_S), np.full(2, M_S)
    )
    with pytest.raises(ValueError, match="outside") as err:
        Simulation(st, dt=DT, width=0.1)
    assert "grain 1" in str(err.value)
    Simulation(st.copy(), dt=DT, width=None)  # no walls: any position is fine


def test_grain_inside_box_is_accepted() -> None:
    st = GrainState.from_arrays(
        np.array([R_S, 0.1 - R_S]), np.array([R_S, R_S]), np.full(2, R_S), np.full(2, M_S)
    )
    sim = Simulation(st, dt=DT, width=0.1)  # touching the walls, inside
    sim.run(1)
    assert sim.step == 1 and np.all(np.isfinite(sim.state.dyn))
    edge = GrainState.from_arrays(
        np.array([0.0, 0.1]), np.zeros(2), np.full(2, R_S), np.full(2, M_S)
    )
    # centres on the boundary satisfy 0 <= x <= width: accepted, no error
    assert Simulation(edge, dt=DT, width=0.1).state.n == 2
