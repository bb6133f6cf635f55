"""The drag experiment end to end on small beds: invariants, trends, files, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from pydantic import ValidationError

from graindrag.bed import BedError, carve, check_depth
from graindrag.checkpoint import checkpoint_path, load_checkpoint
from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment, Experiment, run
from graindrag.io import is_complete, read_result
from graindrag.measure import IntruderRecorder
from graindrag.overrides import build_config

# A 16 cm wide box with 1,600 grains settles to ~9.7 cm: room for depths of 2-5.5 cm.
SMALL = {"grains": 1600, "width": 0.16, "travel": 0.10, "seed": 3, "threads": 1}


@pytest.fixture(scope="session")
def bed_cache(tmp_path_factory: pytest.TempPathFactory):
    """One settled-bed cache for the whole session: each seed settles once."""
    return tmp_path_factory.mktemp("beds")


@pytest.fixture(scope="module")
def circle_run(bed_cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "circle.nc"
    return run(**SMALL, speed=0.3, depth=0.02, cache=bed_cache, out=out)


@pytest.fixture(scope="module")
def half_run(bed_cache):
    return run(**SMALL, speed=1.0, depth=0.03, shape="half_circle", cache=bed_cache)


def test_profiles_sum_to_totals(circle_run) -> None:
    ds = circle_run.dataset
    # Every contact falls in exactly one bin: sums equal totals to rounding (1e-9 relative).
    for name in ("drag", "lift", "contacts"):
        total = ds[name].values
        binned = ds[f"profile_{name}"].sum("phi").values
        np.testing.assert_allclose(binned, total, rtol=1e-9, atol=1e-12)
        faces = ds[f"face_{name}"].sum("face").values
        np.testing.assert_allclose(faces, total, rtol=1e-9, atol=1e-12)
        split = ds[f"{name}_top"].values + ds[f"{name}_bottom"].values
        np.testing.assert_allclose(split, total, rtol=1e-9, atol=1e-12)


def test_half_circle_flat_face_is_the_bottom(half_run) -> None:
    ds = half_run.dataset
    assert list(ds["face"].values) == ["curved", "flat"]
    # The flat side of a half circle lies on the split line, facing down: all of it is bottom.
    flat = ds["face_lift"].sel(face="flat").values
    curved = ds["face_lift"].sel(face="curved").values
    np.testing.assert_allclose(flat + curved, ds["lift"].values, rtol=1e-9, atol=1e-12)
    # grains under the flat face push it up: its mean lift is positive
    assert flat[ds["in_average"].values == 1].mean() > 0
    # every flat-face contact is a bottom contact; the bottom also gets the contacts at the two
    # corners from grains below the split line (corner ties are assigned to the curved face)
    flat_contacts = ds["face_contacts"].sel(face="flat").values
    assert np.all(ds["contacts_bottom"].values >= flat_contacts - 1e-12)
    assert np.all(
        ds["contacts_top"].values <= ds["face_contacts"].sel(face="curved").values + 1e-12
    )


def test_summary_and_file(circle_run) -> None:
    s = circle_run.summary
    for key in (
        "drag_mean",
        "drag_sem",
        "lift_mean",
        "lift_sem",
        "lift_top_mean",
        "lift_bottom_mean",
        "contacts_mean",
        "steps",
        "dt",
        "wall_s",
        "output",
    ):
        assert key in s
    assert s["drag_mean"] > 0 and s["drag_sem"] > 0
    # the run used the whole travel: steps * V * dt covers it to one step
    assert s["steps"] * 0.3 * s["dt"] == pytest.approx(SMALL["travel"], abs=0.3 * s["dt"])
    # measured depth within one large grain diameter of the requested one (surface roughness)
    assert abs(s["depth_measured"] - 0.02) < 0.0034
    assert is_complete(s["output"])
    ds = read_result(s["output"])
    assert ds.attrs["drag_mean"] == pytest.approx(s["drag_mean"], rel=1e-12)
    assert ds["drag"].attrs["units"] == "N"
    assert ds.sizes["snapshot"] == 4
    assert ds.attrs["config.drag.speed"] == pytest.approx(0.3)


def test_drag_grows_with_depth(bed_cache, circle_run) -> None:
    deep = run(**SMALL, speed=0.3, depth=0.055, cache=bed_cache).summary
    shallow = circle_run.summary
    gap = deep["drag_mean"] - shallow["drag_mean"]
    # hydrostatic pressure grows with depth (at 0.3 m/s it dominates the drag): the rise must
    # beat 3 combined standard errors (measured here: 0.134 +- 0.011 N -> 0.202 +- 0.015 N)
    assert gap > 3 * math.hypot(deep["drag_sem"], shallow["drag_sem"])


def test_drag_grows_with_speed(bed_cache, circle_run) -> None:
    fast = run(**SMALL, speed=2.5, depth=0.02, cache=bed_cache).summary
    slow = circle_run.summary
    gap = fast["drag_mean"] - slow["drag_mean"]
    # inertial drag ~ V^2: at 2.5x the speed the rise must beat 3 combined errors
    assert gap > 3 * math.hypot(fast["drag_sem"], slow["drag_sem"])


def test_static_intruder_feels_little_horizontal_force(bed_cache) -> None:
    cfg = RunConfig.model_validate(
        {
            "bed": {"grains": 1600, "seed": 3},
            "container": {"width": 0.16},
            "drag": {"speed": 0.103, "depth": 0.02, "travel": 0.05},
            "numerics": {"threads": 1},
        }
    )
    slow = DragExperiment(cfg, cache=bed_cache).run().summary
    sim, _, _ = DragExperiment(cfg, cache=bed_cache).prepare()
    sim.take_intruder_sums()
    steps = int(0.1 / sim.dt)
    sim.run(steps)
    acc, _, _ = sim.take_intruder_sums()
    fx, fy = acc[0] / steps, acc[1] / steps
    # at rest the horizontal forces balance: well under the slowest drag (factor 5 margin)
    assert abs(fx) < 0.2 * slow["drag_mean"]
    # the bed above pushes down and the bed below holds it up: a finite vertical force
    assert np.isfinite(fy)


def test_deeper_than_bed_is_refused(bed_cache) -> None:
    with pytest.raises(BedError, match="drag.depth"):
        run(**SMALL, speed=1.0, depth=0.5, cache=bed_cache)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"start_x": 0.005}, "left wall"),
        ({"travel": 0.5}, "right wall"),
        ({"shape": "square"}, "shape"),
        ({"speed": "3 cm"}, "speed"),
        ({"speed": -1.0}, "speed"),
    ],
)
def test_bad_run_input(overrides, match, bed_cache) -> None:
    args = {**SMALL, "speed": 1.0, "depth": 0.03, **overrides}
    with pytest.raises((ValidationError, ValueError), match=match):
        run(**args, cache=bed_cache)


class _Hold(Experiment):
    """A protocol of the test's own: the intruder carved into the bed at mid-width and held
    still for 400 steps. It implements only how it starts, records and summarises; the file,
    checkpoints and resume come from :class:`Experiment`."""

    name = "hold"
    title = "graindrag hold run"

    def step_speed(self) -> float:
        return 1.0

    def start(self, settle_wall):
        cfg = self.cfg
        bed = self.settled(settle_wall)
        x0 = 0.5 * cfg.container.width
        iy = check_depth(cfg, self.outline, bed.surface_height)
        sim = self._simulation(carve(bed.state, self.outline, x0, iy), (x0, iy))
        return sim, {"start_step": sim.step, "steps": 400, "every": 20, "x0": x0, "iy": iy}

    def builtin_recorders(self, plan):
        names, bins = self.outline.face_names, self.cfg.measure.profile_bins
        return {"forces": IntruderRecorder(names, bins, 0.0, plan["x0"], plan["iy"])}

    def summarise(self, ds, sim, plan, spent):
        return {"steps": int(sim.step), "contacts_mean": float(ds["contacts"].mean())}


class _FailAt:
    """A stateless observer raising at its ``n``-th sample (None: never)."""

    def __init__(self, n: int | None) -> None:
        self.n, self.calls = n, 0

    def __call__(self, sim) -> None:
        self.calls += 1
        if self.calls == self.n:
            raise RuntimeError("stopped by the test")

    def dataset(self) -> xr.Dataset:
        return xr.Dataset()


def test_a_new_protocol_is_a_subclass(bed_cache, tmp_path) -> None:
    cfg = build_config({**SMALL, "depth": 0.03})
    whole = _Hold(cfg, cache=bed_cache).run()
    assert whole.summary["steps"] == 400 and whole.summary["contacts_mean"] > 0  # in the bed
    assert whole.dataset.sizes["time"] == 20 and "intruder_outline_x" in whole.dataset
    out = tmp_path / "hold.nc"
    with pytest.raises(RuntimeError, match="stopped by the test"):
        _Hold(cfg, cache=bed_cache, observers=[_FailAt(12)]).run(out, checkpoint_every=1)
    assert load_checkpoint(checkpoint_path(out))["protocol"] == {"name": "hold"}
    resumed = _Hold(cfg, cache=bed_cache, observers=[_FailAt(None)]).run(out, resume=True)
    for name in whole.dataset.data_vars:
        a, b = whole.dataset[name].values, resumed.dataset[name].values
        assert np.array_equal(a, b, equal_nan=True), name
    attrs = read_result(out).attrs
    assert attrs["title"] == "graindrag hold run" and attrs["output"] == str(out)
    assert attrs["steps"] == 400 and attrs["config.bed.grains"] == SMALL["grains"]
    # the drag protocol's path checks are not this protocol's
    with pytest.raises(ValueError, match="right wall"):
        DragExperiment(build_config({**SMALL, "travel": 0.5}))
    assert _Hold(build_config({**SMALL, "travel": 0.5})).dt > 0


def test_a_protocol_must_say_how_it_starts_records_and_summarises() -> None:
    """The base class is abstract: a subclass missing one of the protocol's four parts is
    refused when it is made, naming the part, not at the first step of a run."""

    class _Partial(Experiment):
        def step_speed(self) -> float:
            return 1.0

    with pytest.raises(TypeError, match="builtin_recorders|start|summarise"):
        _Partial(build_config({}))
    with pytest.raises(TypeError, match="abstract"):
        Experiment(build_config({}))  # type: ignore[abstract]
