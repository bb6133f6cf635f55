"""Prescribed motion in any direction: velocity vector, drag/lift projections, path checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from graindrag.bed import BedError
from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment, motion_axes, project_forces, run

SMALL = {"grains": 1600, "width": 0.16, "seed": 3, "threads": 1}


def cfg_with(**drag: object) -> RunConfig:
    return RunConfig.model_validate({"drag": drag, "container": {"width": 0.5}})


def test_direction_zero_is_exactly_plus_x_and_leaves_data_untouched(synthetic_result) -> None:
    cfg = cfg_with(travel=0.1)
    assert motion_axes(cfg) == (1.0, 0.0, -0.0, 1.0)
    before = synthetic_result.copy(deep=True)
    out = project_forces(synthetic_result, cfg)
    for name in ("drag", "lift", "profile_drag", "face_lift", "displacement"):
        assert np.array_equal(out[name].values, before[name].values)


@pytest.mark.parametrize("gamma", [math.pi / 2, -math.pi / 2, math.pi, 0.7])
def test_projection_is_a_rotation(synthetic_result, gamma: float) -> None:
    cfg = cfg_with(travel=0.1, direction=gamma)
    fx = -synthetic_result["drag"].values.copy()
    fy = synthetic_result["lift"].values.copy()
    out = project_forces(synthetic_result.copy(deep=True), cfg)
    # drag = -F.e, lift = F.(e turned +90 deg), to rounding (1e-12 relative on O(1) forces)
    e = (math.cos(gamma), math.sin(gamma))
    np.testing.assert_allclose(out["drag"], -(fx * e[0] + fy * e[1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["lift"], -fx * e[1] + fy * e[0], rtol=0, atol=1e-12)
    # |F| is kept; the top + bottom split still sums to the total
    np.testing.assert_allclose(np.hypot(out["drag"], out["lift"]), np.hypot(fx, fy), rtol=1e-12)
    np.testing.assert_allclose(
        out["drag_top"] + out["drag_bottom"], out["drag"], rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(out["displacement"], cfg.drag.speed * out["time"], rtol=1e-15)


def test_direction_range_start_and_walls() -> None:
    with pytest.raises(ValidationError, match="direction"):
        cfg_with(direction=4.0)
    left = cfg_with(direction=math.pi, travel=0.3)
    assert left.resolved_start_x() == pytest.approx(0.5 - 1.5 * 0.0254)
    # the drag path's checks are the drag protocol's (an impact never travels)
    with pytest.raises(ValueError, match="left wall"):
        cfg_with(direction=math.pi, travel=0.48).check_drag_path()
    with pytest.raises(ValueError, match="right wall"):
        cfg_with(direction=0.5, travel=0.6).check_drag_path()
    down = cfg_with(direction=-math.pi / 2, travel=2.0)  # x does not move: no wall is hit
    down.check_drag_path()
    assert down.resolved_start_x() == pytest.approx(1.5 * 0.0254)


def test_a_path_into_the_floor_or_out_of_the_bed_is_refused() -> None:
    # the bed of 1,600 grains in 16 cm is < 12 cm high: 10 cm down from 2 cm deep hits the floor
    with pytest.raises(BedError, match="leave the bed"):
        DragExperiment(
            RunConfig.model_validate(
                {
                    "bed": {"grains": 1600, "seed": 3},
                    "container": {"width": 0.16},
                    "drag": {"depth": 0.02, "travel": 0.10, "direction": -math.pi / 2},
                }
            )
        )
    with pytest.raises(BedError, match="leave the bed"):  # 3 cm up from 2 cm deep
        DragExperiment(
            RunConfig.model_validate(
                {
                    "bed": {"grains": 1600, "seed": 3},
                    "container": {"width": 0.16},
                    "drag": {"depth": 0.02, "travel": 0.03, "direction": math.pi / 2},
                }
            )
        )


def test_plate_pushed_down_feels_an_upward_resisting_force() -> None:
    """A horizontal plate moving straight down (e = (0, -1), lift axis (1, 0)): drag = F_y > 0,
    lift = F_x small by left-right symmetry."""
    res = run(
        **SMALL,
        shape="plate",
        speed=0.2,
        depth=0.02,
        travel=0.02,
        **{
            "drag.direction": -math.pi / 2,
            "measure.transient": 0.005,
            "measure.snapshots": 0,
            "intruder.thickness": 0.004,
        },
    )
    s = res.summary
    ds = res.dataset
    assert s["direction"] == pytest.approx(-math.pi / 2)
    assert ds["displacement"].values[-1] == pytest.approx(0.02, rel=0.05)
    # resisting: the bed pushes the plate up, drag > 0 by many standard errors
    assert s["drag_mean"] > 5 * s["drag_sem"] > 0
    # mirror symmetry of a horizontal plate moving down: |lift| well below the drag
    assert abs(s["lift_mean"]) < 0.3 * s["drag_mean"]


def test_direction_is_refused_outside_the_velocity_mode() -> None:
    with pytest.raises(ValidationError, match="drag.direction"):
        RunConfig.model_validate(
            {
                "drag": {"direction": 0.5, "motion": "force", "force": 0.1, "travel": 0.1},
                "container": {"width": 0.5},
            }  # fmt: skip
        )
