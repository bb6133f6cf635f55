"""Several rigid bodies in one bed ([[body]], kernels/bodies.py): conservation with two free
bodies, a further body computed exactly as the first, the stop when bodies meet, bitwise
resume with a table-driven further body, far-apart bodies as lone ones, and the input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_motion import _cluster_and_body  # the same cluster (tests/physics on the path)

from graindrag.config import BodySpec, Contact, Numerics, RunConfig, flatten_for_attrs
from graindrag.intruder import make_outline
from graindrag.kernels.layout import FX, FY, I_OMEGA, I_VX, I_VY, I_X, I_Y, TQ, VX, VY, W, X, Y
from graindrag.motion import Motion
from graindrag.simulation import Body, Simulation, SimulationBlowup, auto_dt
from graindrag.state import GrainState

M_B = 5e-3  # each body's mass (kg): ~100 grains
NUM = Numerics(threads=1, dt_speed=2.0)
DT = auto_dt(34.9e-6, Contact().kappa, 2.0, 50.0)


def _cluster(rng: np.random.Generator) -> GrainState:
    """The loose cluster of 48 spinning grains of the one-body impact tests, x in [0, 26] mm,
    centred on y = 0."""
    return _cluster_and_body(rng)[0]


def _free(inertia: float) -> Motion:
    return Motion(mode="free", mass=M_B, inertia=inertia, gravity=False, locks=frozenset())


def _two_bodies(state: GrainState, *, swap: bool = False, first_free: bool = True) -> Simulation:
    """A spinning ellipse thrown at the cluster from the left, a circle at rest on its right
    (both free); ``swap`` makes the circle the first body and the ellipse the further one."""
    ellipse = (make_outline("ellipse", semi_major=0.008, semi_minor=0.004), (-0.0115, 0.001),
               (0.6, 0.05), 0.4, -30.0, _free(M_B * 2e-5))  # fmt: skip
    circle = (make_outline("circle", diameter=0.012), (0.0355, -0.002), (0.0, 0.0), 0.0, 0.0,
              _free(M_B * 1.8e-5))  # fmt: skip
    first, second = (circle, ellipse) if swap else (ellipse, circle)
    if not first_free:
        first = (*first[:5], Motion())
    outline, pos, vel, angle, spin, motion = first
    return Simulation(
        state, dt=DT, gravity=0.0, intruder=outline, intruder_position=pos,
        intruder_velocity=vel, intruder_angle=angle, intruder_spin=spin, motion=motion,
        numerics=NUM, bodies=[Body(*second)],
    )  # fmt: skip


def _momenta(sim: Simulation) -> tuple[np.ndarray, float]:
    """Linear momentum and angular momentum about the origin of grains + both bodies."""
    s = sim.state
    m = s.mass
    d = s.dyn
    p = np.array([np.sum(m * d[VX]), np.sum(m * d[VY])])
    lz = float(np.sum(m * (d[X] * d[VY] - d[Y] * d[VX])) + np.sum(0.5 * m * s.radius**2 * d[W]))
    for ist, mot in ((sim.ist, sim.motion), (sim.bist[0], sim.body_motions[0])):
        p += mot.mass * np.array([ist[I_VX], ist[I_VY]])
        lz += mot.mass * (ist[I_X] * ist[I_VY] - ist[I_Y] * ist[I_VX]) + mot.inertia * ist[I_OMEGA]
    return p, lz


def test_two_free_bodies_conserve_momentum_and_angular_momentum() -> None:
    """Gravity and walls off, damping and friction on: the ellipse ploughs into the cluster,
    which pushes the circle. Every contact force on a body is minus the grain's, applied at
    the contact point, so the total momentum and angular momentum stay constant to rounding
    while both bodies exchange them with the grains."""
    sim = _two_bodies(_cluster(np.random.default_rng(11)))
    p0, l0 = _momenta(sim)
    worst_p = worst_l = 0.0
    touched = np.zeros(2)
    for _ in range(40):
        sim.run(200)
        touched += [sim.take_body_sums(0)[0][3], sim.take_body_sums(1)[0][3]]
        p, lz = _momenta(sim)
        worst_p = max(worst_p, float(np.abs(p - p0).max()))
        worst_l = max(worst_l, abs(lz - l0))
    assert touched.min() > 50  # contact-steps on each body: both took part
    assert sim.bist[0, I_VX] > 0.02  # the circle was pushed along +x by the grains
    # rounding: ~1e-16 relative per operation on momenta ~3e-3 kg m/s over 8000 steps
    assert worst_p < 1e-12 * M_B * 0.6 * 1e3
    l_scale = M_B * 0.6 * 0.03 + M_B * 2e-5 * 30.0
    assert worst_l < 1e-9 * l_scale


def test_a_further_body_is_computed_as_the_first() -> None:
    """The same two bodies with their roles swapped give the same motion: the further body
    goes through the first body's own motion and contact functions. Only the order in which
    the two bodies' contact forces are added to a grain differs, so the states agree to
    rounding (1e-12 m after 1,500 steps; chaos amplifies 1e-18 m by far less than 1e6 here)."""
    rng = np.random.default_rng(5)
    state = _cluster(rng)
    a = _two_bodies(state.copy())
    b = _two_bodies(state.copy(), swap=True)
    for _ in range(3):
        a.run(500)
        b.run(500)
    assert np.allclose(a.ist[[I_X, I_Y]], b.bist[0, [I_X, I_Y]], rtol=0, atol=1e-12)
    assert np.allclose(a.bist[0, [I_X, I_Y]], b.ist[[I_X, I_Y]], rtol=0, atol=1e-12)
    ga, gb = a.state.ordered(), b.state.ordered()
    assert np.allclose(ga.dyn[[X, Y]], gb.dyn[[X, Y]], rtol=0, atol=1e-12)
    assert abs(a.ist[I_X] - (-0.0115)) > 5e-3  # the ellipse moved, through the grains
    assert np.abs(a.frc[[FX, FY, TQ]]).max() > 0.0


def test_bodies_that_meet_stop_the_run_with_a_diagnostic() -> None:
    """Two bodies flying at each other with nothing between: the step loop stops when their
    bounding circles meet and names both, rather than letting them pass through each other."""
    lone = GrainState.from_arrays(np.array([1.0]), np.array([1.0]), np.array([1.5e-3]),
                                  np.array([34.9e-6]))  # fmt: skip
    circle = make_outline("circle", diameter=0.01)
    sim = Simulation(
        lone, dt=DT, gravity=0.0, intruder=circle, intruder_position=(0.0, 0.0),
        intruder_velocity=(0.5, 0.0), numerics=NUM,
        bodies=[Body(circle, (0.03, 0.0), (-0.5, 0.0))],
    )  # fmt: skip
    with pytest.raises(SimulationBlowup, match=r"bodies 0 and 1 met .* not modelled"):
        sim.run(100_000)
    # they met when the centres came within 2 radii: after (0.03 - 0.01) / 1 m/s = 0.02 s
    assert sim.step * DT == pytest.approx(0.02, abs=2 * DT)


def test_checkpointed_simulation_with_a_path_body_continues_bitwise() -> None:
    """get_state/set_state mid-run (the further body on a prescribed path) continues bit for
    bit: the further bodies' state, motion vectors and sums are in the checkpoint."""
    from graindrag.trajectory import build_path

    cfg = RunConfig.model_validate({"drag": {"motion": "path", "speed": 0.3, "path": [
        {"kind": "table", "table": {"t": [0.0, 0.01, 0.03], "x": [0.0, -0.001, -0.006],
                                    "y": [0.0, 0.002, 0.001]}}]}})  # fmt: skip
    path_motion = Motion(mode="path", path=build_path(cfg)[0])
    state = _cluster(np.random.default_rng(2))

    def fresh() -> Simulation:
        sim = _two_bodies(state.copy(), first_free=False)
        sim.set_body_motion(1, path_motion)
        return sim

    whole = fresh()
    whole.run(1200)
    cut = fresh()
    cut.run(700)
    saved = cut.get_state()
    resumed = fresh()
    resumed.set_state(saved)
    resumed.run(500)
    for name in ("bist", "bmpar", "bacc", "bprof", "ist", "frc"):
        assert np.array_equal(getattr(whole, name), getattr(resumed, name)), name
    assert np.array_equal(whole.state.dyn, resumed.state.dyn)
    assert whole.bmpar[0, 14] == 1200.0  # the path's clock (MP_CLOCK) counted every step


def test_one_body_adds_nothing_to_the_result_attributes() -> None:
    """Without [[body]] the configuration attributes are those of before (no config.body)."""
    assert "body" not in flatten_for_attrs(RunConfig())
    cfg = RunConfig.model_validate({"body": [{"drag": {"start_x": 0.5}}]})
    assert "body" in flatten_for_attrs(cfg)


@pytest.mark.parametrize(
    ("body", "other", "match"),
    [
        ({"drag": {"travel": 0.1}}, {}, r"\[\[body\]\] 1 \(body1\): drag.travel is the run's"),
        ({"drag": {"speed": 3.0}}, {}, r"needs a step made for 6 m/s"),
        ({"fixed": True, "drag": {"speed": 0.5}}, {}, r"fixed body takes drag.start_x"),
        ({"drag": {"start_x": 2.0}}, {}, r"\[\[body\]\] 1 \(body1\): .*drag.start_x=2"),
        ({"name": "rear", "intruder": {"shape": "wheel", "grousers": 4}}, {},
         r"\[\[body\]\] 1 \(rear\)"),
        ({"drag": {"start_x": 0.5}}, {"contact": {"tangential": "spring"}}, r"not available"),
        ({"drag": {"start_x": 0.5}}, {"bed": {"insertion": "settle_with"}}, r"carve"),
    ],
)  # fmt: skip
def test_bad_bodies_are_refused_by_name(body: dict, other: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RunConfig.model_validate({"body": [body], **other})


def test_a_body_inherits_the_intruder_and_its_drag() -> None:
    """What a [[body]] leaves out it takes from [intruder] and [drag]; another shape or motion
    starts from their defaults."""
    cfg = RunConfig.model_validate({
        "intruder": {"shape": "ellipse", "semi_major": 0.02},
        "drag": {"speed": 0.5, "depth": 0.05},
        "body": [{"drag": {"start_x": 0.6}}, {"intruder": {"shape": "circle"}, "fixed": True}],
    })  # fmt: skip
    one, two = cfg.body_config(1), cfg.body_config(2)
    assert one.intruder.semi_major == 0.02 and one.drag.speed == 0.5 and one.drag.depth == 0.05
    assert one.drag.start_x == 0.6 and one.drag.travel is None
    assert two.intruder.shape == "circle" and two.intruder.diameter == 0.0254
    assert cfg.body_name(2) == "body2" and isinstance(cfg.body[1], BodySpec)


def test_overlapping_bodies_are_refused_before_the_run(tmp_path) -> None:
    """Bodies whose bounding circles overlap at the start, or would on their straight
    paths (a faster body catching up), are refused before any drag step, naming both."""
    import graindrag
    from graindrag.experiment import config_from_overrides

    base = config_from_overrides(grains=900, width=0.15, seed=3, threads=1, depth=0.012,
                                 speed=0.3, diameter=0.012, travel=0.1,
                                 **{"drag.start_x": 0.02})  # fmt: skip
    catch_up = RunConfig.model_validate({**base.model_dump(exclude_unset=True), "body": [
        {"drag": {"start_x": 0.05, "speed": 0.1}}]})  # fmt: skip
    # closing at 0.2 m/s from 3 cm to two radii (1.2 cm): at t = 0.09 s
    with pytest.raises(ValueError, match=r"intruder \(body 0\) and \[\[body\]\] 1 .* t = 0.09"):
        graindrag.run(catch_up, cache=tmp_path)


@pytest.mark.slow
def test_two_bodies_far_apart_each_drag_as_alone(tmp_path) -> None:
    """Two circles 14 cm apart in one bed drag each as it does alone in the same bed (same
    seed): the means agree within 3 combined standard errors plus 5% (the bodies' shares of
    the bed differ by the grains each carves out)."""
    import graindrag
    from graindrag.experiment import config_from_overrides

    common = {"grains": 2400, "width": 0.32, "seed": 4, "threads": 1, "speed": 1.03,
              "depth": 0.03, "travel": 0.09, "diameter": 0.0254,
              "measure.transient": 0.03}  # fmt: skip
    beds = tmp_path / "beds"
    left = config_from_overrides(**common, **{"drag.start_x": 0.04})
    right = config_from_overrides(**common, **{"drag.start_x": 0.18})
    both = RunConfig.model_validate({**left.model_dump(exclude_unset=True),
                                     "body": [{"drag": {"start_x": 0.18}}]})  # fmt: skip
    pair = graindrag.run(both, cache=beds).summary
    alone = [graindrag.run(c, cache=beds).summary for c in (left, right)]
    for (mean, sem), lone in (((pair["drag_mean"], pair["drag_sem"]), alone[0]),
                              ((pair["body1_drag_mean"], pair["body1_drag_sem"]), alone[1])):
        tol = 3.0 * math.hypot(sem, lone["drag_sem"]) + 0.05 * lone["drag_mean"]
        assert mean == pytest.approx(lone["drag_mean"], abs=tol)
    assert pair["bodies"] == 2 and pair["body1_contacts_mean"] > 3


@pytest.mark.slow
def test_a_run_with_a_table_driven_body_resumes_bitwise(tmp_path, stop_and_resume) -> None:
    """A drag run with a second body on a table path, stopped after a checkpoint and resumed,
    equals the uninterrupted run bit for bit, every body variable included."""
    from graindrag.experiment import config_from_overrides

    table = {"t": [0.0, 0.04, 0.08, 0.12], "x": [0.0, 0.0, 0.01, 0.024],
             "y": [0.0, -0.006, -0.008, -0.008], "angle": [0.0, 0.1, 0.2, 0.2]}  # fmt: skip
    base = config_from_overrides(
        grains=900, width=0.15, seed=3, threads=1, depth=0.012, speed=0.3, diameter=0.012,
        travel=0.036, **{"drag.start_x": 0.02, "measure.transient": 0.0,
                         "measure.sample_interval": 0.002},
    )  # fmt: skip
    cfg = RunConfig.model_validate({**base.model_dump(exclude_unset=True), "body": [{
        "intruder": {"shape": "plate", "length": 0.015, "thickness": 0.003},
        "drag": {"start_x": 0.09, "motion": "path",
                 "path": [{"kind": "table", "table": table}]}}]})  # fmt: skip
    whole, resumed = stop_and_resume(cfg, tmp_path / "beds", tmp_path / "cut.nc", 30)
    names = [n for n in whole.data_vars if str(n).startswith("body_") and n != "body_name"]
    assert len(names) > 10
    for name in [*names, "drag", "lift"]:
        assert np.array_equal(resumed[name].values, whole[name].values, equal_nan=True), name
    assert list(resumed["body_name"].values) == ["intruder", "body1"]


def test_a_pushed_body_that_reaches_a_wall_ends_the_run(tmp_path) -> None:
    """Bodies do not touch the walls: a pushed body ends the run when its bounding circle
    reaches one (as the intruder's travel window does), before it could pass through."""
    import graindrag
    from graindrag.experiment import config_from_overrides

    base = config_from_overrides(grains=900, width=0.15, seed=3, threads=1, depth=0.012,
                                 speed=0.3, diameter=0.012, travel=0.05,
                                 **{"drag.start_x": 0.02})  # fmt: skip
    pushed = {"start_x": 0.11, "motion": "force", "force": [0.1, 0.0], "speed": 0.1}
    cfg = RunConfig.model_validate({**base.model_dump(exclude_unset=True),
                                    "body": [{"drag": pushed}]})  # fmt: skip
    s = graindrag.run(cfg, cache=tmp_path).summary
    planned = math.ceil(0.05 / 0.3 / s["dt"])
    assert s["steps"] < 0.9 * planned  # stopped early
    assert 0.15 - 0.006 - 0.002 < s["body1_x"] < 0.15 - 0.006 + 0.002  # at the wall, within
    # a sample's travel (the body moves < 2 mm between samples at these speeds)


def test_an_impact_refuses_further_bodies() -> None:
    from graindrag.impact import ImpactExperiment

    cfg = RunConfig.model_validate({"body": [{"drag": {"start_x": 0.5}}]})
    with pytest.raises(ValueError, match=r"\[\[body\]\]: an impact drops one body"):
        ImpactExperiment(cfg, speed=1.0)
