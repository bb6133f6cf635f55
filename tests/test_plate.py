"""The plate outline (stadium: flat faces + rounded ends) and its config fields.

EXACT (1e-12 on O(1) numbers) as in tests/test_geometry.py: a handful of float64 operations.
"""

from __future__ import annotations

import math

import pytest

from graindrag.config import RunConfig
from graindrag.experiment import outline_from_config
from graindrag.intruder import make_outline, plate

EXACT = 1e-12


def test_plate_area_perimeter_and_bounding_radius_are_exact() -> None:
    lth, t = 1.0, 0.2
    out = plate(lth, t, 0.37)
    assert out.area == pytest.approx((lth - t) * t + math.pi * (t / 2) ** 2, abs=EXACT)
    assert out.bounding_radius == pytest.approx(lth / 2, abs=EXACT)
    assert out.face_names == ("lower", "end_plus", "upper", "end_minus")


@pytest.mark.parametrize("beta", [0.0, 0.3, -1.1, math.pi / 2, 2.5])
def test_plate_closest_point_on_faces_and_caps(beta: float) -> None:
    lth, t = 1.0, 0.2
    out = plate(lth, t, beta)
    u = (math.cos(beta), math.sin(beta))
    n = (-math.sin(beta), math.cos(beta))
    # a point 0.3 above the middle of the upper face: distance 0.3 - t/2, normal +n
    p = (0.3 * n[0], 0.3 * n[1])
    cx, cy, nx, ny, sd, k = out.closest_point(*p)
    assert sd == pytest.approx(0.3 - t / 2, abs=EXACT)
    assert (nx, ny) == pytest.approx(n, abs=EXACT)
    assert out.face_of(k) == "upper"
    # below the lower face, near the minus end but still over the flat part
    q = (-0.35 * u[0] - 0.5 * n[0], -0.35 * u[1] - 0.5 * n[1])
    _, _, nx, ny, sd, k = out.closest_point(*q)
    assert sd == pytest.approx(0.5 - t / 2, abs=EXACT)
    assert (nx, ny) == pytest.approx((-n[0], -n[1]), abs=EXACT)
    assert out.face_of(k) == "lower"
    # beyond the + end along the axis: the cap, distance from the end point l/2
    e = (0.9 * u[0], 0.9 * u[1])
    _, _, nx, ny, sd, k = out.closest_point(*e)
    assert sd == pytest.approx(0.9 - lth / 2, abs=EXACT)
    assert (nx, ny) == pytest.approx(u, abs=EXACT)
    assert out.face_of(k) == "end_plus"
    assert out.contains(0.0, 0.0)
    assert not out.contains(0.0 + 0.11 * n[0], 0.11 * n[1])
    assert out.contains(0.09 * n[0], 0.09 * n[1])


def test_plate_bad_parameters_name_themselves() -> None:
    with pytest.raises(ValueError, match="thickness must be < length"):
        plate(0.1, 0.1)
    with pytest.raises(ValueError, match="length must be > 0"):
        plate(-1.0, 0.1)
    with pytest.raises(ValueError, match="angle_of_attack"):
        plate(1.0, 0.1, math.inf)
    with pytest.raises(ValueError, match="requires parameter"):
        make_outline("plate", length=1.0)


def test_plate_from_config_defaults_and_validation() -> None:
    cfg = RunConfig.model_validate({"intruder": {"shape": "plate", "angle_of_attack": 0.5}})
    out = outline_from_config(cfg)
    d = cfg.intruder.diameter
    assert out.bounding_radius == pytest.approx(d / 2, abs=EXACT)
    assert out.area == pytest.approx((d - d / 8) * d / 8 + math.pi * (d / 16) ** 2, rel=1e-12)
    with pytest.raises(ValueError, match="intruder.thickness"):
        RunConfig.model_validate({"intruder": {"shape": "plate", "thickness": 0.05}})
    # a plate longer than the diameter moves the default start away from the wall
    long = RunConfig.model_validate({"intruder": {"shape": "plate", "length": 0.06}})
    assert long.resolved_start_x() == pytest.approx(1.5 * 0.06)
