"""The intruder as a rigid body (graindrag.motion): ballistic flight, conservation laws with the
grains, locked dofs, bitwise checkpoint continuation in every mode, mass and inertia."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graindrag.config import Contact, Numerics, RunConfig
from graindrag.intruder import make_outline
from graindrag.kernels.layout import I_ANGLE, I_OMEGA, I_VX, I_VY, I_X, I_Y, VX, VY, W, X, Y
from graindrag.motion import DOFS, Motion, mass_and_inertia, motion_from_config
from graindrag.simulation import Simulation, auto_dt
from graindrag.state import GrainState

G = 9.81
M_I = 5e-3  # intruder mass in the cluster tests (kg): ~100 grains
NUM = Numerics(threads=1, dt_speed=2.0)


def _lone_grain() -> GrainState:
    """One grain far from everything (a Simulation needs at least one)."""
    return GrainState.from_arrays(
        np.array([5.0]), np.array([5.0]), np.array([1.5e-3]), np.array([34.9e-6])
    )


def test_ballistic_flight_to_round_off() -> None:
    """Velocity Verlet is exact for constant acceleration: x = x0 + v t, y = y0 + u t - g t^2/2."""
    outline = make_outline("ellipse", semi_major=0.01, semi_minor=0.005)
    motion = Motion(mode="free", mass=M_I, inertia=1e-7, locks=frozenset())
    dt = 1e-5
    v0, u0, w0 = 0.3, 1.2, 7.0
    sim = Simulation(
        _lone_grain(), dt=dt, gravity=G, intruder=outline, intruder_position=(0.1, 0.2),
        intruder_velocity=(v0, u0), intruder_spin=w0, motion=motion, numerics=NUM,
    )  # fmt: skip
    worst = 0.0
    for _ in range(20):
        sim.run(500)
        t = sim.time
        ist = sim.ist
        err = max(
            abs(ist[I_X] - (0.1 + v0 * t)),
            abs(ist[I_Y] - (0.2 + u0 * t - 0.5 * G * t * t)),
            abs(ist[I_ANGLE] - w0 * t) * 0.01,  # as an arc length on the body (m)
        )
        worst = max(worst, err)
        # two half kicks a step, each rounding by <= eps/2 of |v| ~ 1.2 m/s
        kicks = 2 * sim.step
        assert ist[I_VY] == pytest.approx(u0 - G * t, abs=kicks * 1.2 * 1.2e-16)
        assert ist[I_VX] == v0 and ist[I_OMEGA] == w0  # no force: exactly constant
    # 10,000 steps of positions ~0.3 m: accumulated rounding ~ steps * eps * 0.3 = 7e-13 m
    assert worst < 2e-12


def _cluster_and_body(rng: np.random.Generator) -> tuple[GrainState, float]:
    """A loose triangular cluster of 48 grains; returns the state and its left edge x."""
    nx, ny = 8, 6
    a = 3.3e-3
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = (i + 0.5 * (j % 2)).ravel() * a + rng.uniform(-1e-4, 1e-4, nx * ny)
    y = (j.ravel() - 0.5 * (ny - 1)) * a * math.sqrt(3.0) / 2.0 + rng.uniform(-1e-4, 1e-4, nx * ny)
    r = np.where(rng.random(nx * ny) < 0.5, 1.5e-3, 1.6e-3)
    m = 34.9e-6 * (r / 1.5e-3) ** 2
    w = rng.uniform(-20.0, 20.0, nx * ny)
    return GrainState.from_arrays(x, y, r, m, spin=w), float(x.min() - r.max())


def _momenta(sim: Simulation) -> tuple[np.ndarray, float]:
    """Total linear momentum and angular momentum about the origin of grains + intruder."""
    s = sim.state
    m = s.mass
    inertia = 0.5 * m * s.radius**2
    d = s.dyn
    p = np.array([np.sum(m * d[VX]), np.sum(m * d[VY])])
    lz = float(np.sum(m * (d[X] * d[VY] - d[Y] * d[VX])) + np.sum(inertia * d[W]))
    mot = sim.motion
    ist = sim.ist
    p += mot.mass * np.array([ist[I_VX], ist[I_VY]])
    lz += mot.mass * (ist[I_X] * ist[I_VY] - ist[I_Y] * ist[I_VX]) + mot.inertia * ist[I_OMEGA]
    return p, lz


def test_momentum_and_angular_momentum_conserved_in_impact() -> None:
    """A spinning ellipse hits a cluster (gravity off, damping and friction on): the contact
    forces and torques on the body are exactly the grains' reactions, so total momentum and
    angular momentum stay constant to rounding while the body loses and shares them."""
    rng = np.random.default_rng(11)
    state, left = _cluster_and_body(rng)
    outline = make_outline("ellipse", semi_major=0.008, semi_minor=0.004)
    motion = Motion(mode="free", mass=M_I, inertia=M_I * 2e-5, locks=frozenset())
    dt = auto_dt(34.9e-6, Contact().kappa, 2.0, 50.0)
    sim = Simulation(
        state, dt=dt, gravity=0.0, intruder=outline, intruder_position=(left - 0.0095, 0.001),
        intruder_velocity=(0.6, 0.05), intruder_spin=-30.0, intruder_angle=0.4, motion=motion,
        numerics=NUM,
    )  # fmt: skip
    p0, l0 = _momenta(sim)
    body_p0 = M_I * 0.6
    worst_p = 0.0
    worst_l = 0.0
    touched = 0.0
    for _ in range(30):
        sim.run(200)
        acc, _, _ = sim.take_intruder_sums()
        touched += acc[3]
        p, lz = _momenta(sim)
        worst_p = max(worst_p, float(np.abs(p - p0).max()))
        worst_l = max(worst_l, abs(lz - l0))
    assert touched > 100  # contact-steps: the body really ploughed into the cluster
    vx_end = sim.ist[I_VX]
    assert vx_end < 0.9 * 0.6  # and lost a real part of its momentum to the grains
    # rounding: ~1e-16 relative per operation on momenta ~3e-3 kg m/s over 6000 steps
    assert worst_p < 1e-12 * body_p0 * 1e3
    l_scale = M_I * 0.6 * 0.03 + motion.inertia * 30.0
    assert worst_l < 1e-9 * l_scale


def test_locked_dofs_stay_exactly_fixed() -> None:
    """A force at 45 degrees pushes the body into the cluster with y and rotation locked:
    y and the angle do not change by a bit, x moves, the contacts push back."""
    rng = np.random.default_rng(3)
    state, left = _cluster_and_body(rng)
    outline = make_outline("half_circle", diameter=0.0127)
    motion = Motion(
        mode="force", mass=M_I, inertia=1e-7, force=(0.05, 0.05), locks=frozenset({"y", "rotation"})
    )
    dt = auto_dt(34.9e-6, Contact().kappa, 2.0, 50.0)
    y0 = 0.0012345
    sim = Simulation(
        state, dt=dt, gravity=G, intruder=outline, intruder_position=(left - 0.0066, y0),
        intruder_angle=0.25, motion=motion, numerics=NUM,
    )  # fmt: skip
    sim.run(4000)
    acc, _, _ = sim.take_intruder_sums()
    assert sim.ist[I_Y] == y0 and sim.ist[I_ANGLE] == 0.25
    assert sim.ist[I_VY] == 0.0 and sim.ist[I_OMEGA] == 0.0
    assert sim.ist[I_X] > left - 0.0066 + 1e-3
    assert acc[3] > 0 and acc[0] < 0.0  # grains pushed back (-x) on the body


def _mode_sim(mode: str) -> Simulation:
    """A body in each mode working on a cluster resting on the floor of a box (gravity on)."""
    rng = np.random.default_rng(7)
    state, left = _cluster_and_body(rng)
    state.dyn[X] += 0.02 - left
    state.dyn[Y] += 0.012
    outline = make_outline("ellipse", semi_major=0.006, semi_minor=0.004)
    motions = {
        "velocity": (Motion(), (0.4, 0.0), 5.0),
        "force": (
            Motion(mode="force", mass=M_I, inertia=4e-8, force=(0.08, 0.0),
                   locks=frozenset({"y", "rotation"})),
            (0.0, 0.0), 0.0,
        ),
        "spring": (
            Motion(mode="spring", mass=M_I, inertia=4e-8, spring_k=40.0,
                   anchor_velocity=(0.3, 0.0), locks=frozenset({"y"})),
            (0.0, 0.0), 0.0,
        ),
        "free": (Motion(mode="free", mass=M_I, inertia=4e-8, locks=frozenset()), (0.5, -0.2), 3.0),
    }  # fmt: skip
    motion, velocity, spin = motions[mode]
    dt = auto_dt(34.9e-6, Contact().kappa, 2.0, 50.0)
    sim = Simulation(
        state, dt=dt, gravity=G, width=0.08, intruder=outline, intruder_position=(0.012, 0.016),
        motion=motion, intruder_velocity=velocity, intruder_spin=spin, numerics=NUM,
    )  # fmt: skip
    return sim


@pytest.mark.parametrize("mode", ["velocity", "force", "spring", "free"])
def test_checkpoint_resume_is_bitwise_in_every_mode(mode: str) -> None:
    """get_state after 1500 steps, 1500 more in a fresh Simulation == 3000 in one go."""
    one = _mode_sim(mode)
    one.run(3000)
    part = _mode_sim(mode)
    part.run(1500)
    saved = part.get_state()
    other = _mode_sim("velocity")  # a different motion: everything must come from the state
    other.set_state(saved)
    other.run(1500)
    assert other.step == one.step
    assert np.array_equal(other.state.dyn, one.state.dyn)
    assert np.array_equal(other.ist, one.ist)
    assert np.array_equal(other.acc, one.acc)
    if mode != "velocity":
        start = _mode_sim(mode).ist
        assert one.ist[I_X] != start[I_X]  # the body really moved under the forces


def test_prescribed_spin_turns_the_outline() -> None:
    """Velocity mode with a spin: the angle advances at omega; an ellipse in a cluster closing
    in on it feels a torque opposing the spin (grains dragged and pushed by its surface)."""
    rng = np.random.default_rng(5)
    state, left = _cluster_and_body(rng)
    cx = float(np.mean(state.dyn[X]))
    dx = state.dyn[X] - cx
    dy = state.dyn[Y]
    dist = np.hypot(dx, dy)
    keep = dist > 0.0075
    inward = -0.05 / dist[keep]  # grains close in on the body at 5 cm/s
    state = GrainState.from_arrays(
        state.dyn[X][keep], dy[keep], state.radius[keep], state.mass[keep],
        vx=inward * dx[keep], vy=inward * dy[keep],
    )  # fmt: skip
    outline = make_outline("ellipse", semi_major=0.006, semi_minor=0.002)
    dt = auto_dt(34.9e-6, Contact().kappa, 2.0, 50.0)
    sim = Simulation(
        state, dt=dt, gravity=0.0, intruder=outline, intruder_position=(cx, 0.0),
        intruder_spin=100.0, numerics=NUM,
    )  # fmt: skip
    sim.run(6000)
    acc, _, _ = sim.take_intruder_sums()
    assert sim.ist[I_ANGLE] == pytest.approx(100.0 * sim.time, rel=1e-12)
    assert acc[3] > 0 and acc[2] < 0.0  # contacts; mean torque against the spin


def test_mass_and_inertia_of_a_steel_disk() -> None:
    """Default: 7850 kg/m^3 x (2/3 mean grain diameter) x area; disk inertia m R^2 / 2."""
    cfg = RunConfig.model_validate({"drag": {"motion": "free"}})
    outline = make_outline("circle", diameter=0.0254)
    mass, inertia = mass_and_inertia(cfg, outline)
    thickness = 2.0 / 3.0 * cfg.grains.d_mean
    assert mass == pytest.approx(7850.0 * thickness * math.pi * 0.0127**2, rel=1e-12)
    assert inertia == pytest.approx(0.5 * mass * 0.0127**2, rel=1e-5)  # 4000-gon
    motion, velocity = motion_from_config(cfg, outline)
    assert motion.locks == frozenset() and velocity == (0.0, 0.0)
    forced = RunConfig.model_validate({"drag": {"motion": "force", "force": "0.2 N"}})
    motion, _ = motion_from_config(forced, outline)
    assert motion.locks == frozenset({"y", "rotation"}) and motion.force == (0.2, 0.0)
    assert set(DOFS) == {"x", "y", "rotation"}


@pytest.mark.parametrize(
    ("drag", "match"),
    [
        ({"motion": "spring"}, "spring_k is required"),
        ({"motion": "velocity", "lock": "y"}, "must keep x and y locked"),
    ],
)
def test_bad_motion_input(drag: dict, match: str) -> None:
    cfg = RunConfig.model_validate({"drag": drag})
    with pytest.raises(ValueError, match=match):
        motion_from_config(cfg, make_outline("circle", diameter=0.0254))


def test_bad_lock_name_is_refused() -> None:
    with pytest.raises(ValueError, match="drag.lock"):
        RunConfig.model_validate({"drag": {"motion": "free", "lock": "z"}})


def test_free_rotation_needs_the_centroid_at_the_reference_point() -> None:
    """A half circle's reference point is the centre of its flat side, 4R/(3 pi) from its
    centroid: free rotation about it would miss gravity's torque, so it is refused; locked
    rotation and centred shapes are accepted."""
    from graindrag.config import RunConfig
    from graindrag.experiment import outline_from_config
    from graindrag.motion import motion_from_config

    def motion(shape: str, lock: str | None) -> None:
        cfg = RunConfig.model_validate(
            {"intruder": {"shape": shape}, "drag": {"motion": "free", "lock": lock}}
        )
        motion_from_config(cfg, outline_from_config(cfg))

    with pytest.raises(ValueError, match=r"centroid is at \(.*0\.00539"):
        motion("half_circle", None)  # 4 R / (3 pi) = 5.39 mm for R = 1.27 cm
    motion("half_circle", "rotation")
    motion("ellipse", None)
