"""``rft predict --sinkage``: a wheel placed by its rim's lowest point, centre above the surface.

The DEM reports a wheel's ``sinkage_mean`` (rim's lowest point below the surface); a wheel that
sinks less than its radius has its centre above the surface, which ``--depth`` (> 0) cannot
say. Checked against the closed form of a partly submerged circle under a constant alpha.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.rft.model import NAMES, coefficient_vector

RADIUS = 0.0254


def constant_table(path: Path, a: float) -> Path:
    """An RFT table file whose only coefficient is A00 = a: alpha_z = a on every leading
    element, alpha_x = 0, no dynamic term."""
    coef = coefficient_vector({"A00": a})
    xr.Dataset({"coef": ("name", coef)}, coords={"name": list(NAMES)}).to_netcdf(path)
    return path


def predict_json(*args: str) -> dict:
    res = CliRunner().invoke(app, ["rft", "predict", "--json", *args])
    assert res.exit_code == 0, res.output
    return json.loads(res.output.strip().splitlines()[-1])


@pytest.mark.parametrize("sinkage", [0.004, 0.01, 0.02])
def test_a_shallow_wheel_has_the_closed_form_lift(tmp_path: Path, sinkage: float) -> None:
    """Centre at D = S - R < 0. Leading elements (cos th > 0) below the surface
    (D - R sin th > 0, th < th0 = asin(D / R)) each carry a (D - R sin th) R dth, so
    lift = a R [D (th0 + pi/2) + R cos th0] and drag = 0."""
    a = 300.0
    table = constant_table(tmp_path / "a00.nc", a)
    out = predict_json("--shape", "wheel", "--set", f"intruder.diameter={2 * RADIUS}",
                       "--sinkage", f"{sinkage} m", "--speed", "5 cm/s",
                       "--rft", str(table))  # fmt: skip
    depth = sinkage - RADIUS
    th0 = math.asin(depth / RADIUS)
    expected = a * RADIUS * (depth * (th0 + math.pi / 2) + RADIUS * math.cos(th0))
    assert out["depth"] == pytest.approx(depth, rel=1e-12)
    # 1e-3: the one element of 720 that straddles the surface counts whole or not at all,
    # at most a ds^2 / 2 = 7e-6 N with ds = 2 pi R / 720, 6e-4 of the smallest lift here
    assert out["lift"] == pytest.approx(expected, rel=1e-3)
    assert abs(out["drag"]) < 1e-12 * expected


def test_sinkage_is_the_rim_not_the_grousers_and_matches_depth(tmp_path: Path) -> None:
    """With grousers the centre still sits at S - R (the DEM's sinkage is the rim's), so a
    grouser tip reaches h deeper; below one radius --sinkage S is --depth S - R exactly."""
    table = str(constant_table(tmp_path / "a00.nc", 300.0))
    wheel = ["--shape", "wheel", "--set", f"intruder.diameter={2 * RADIUS}", "--set",
             "intruder.grousers=8", "--set", "intruder.grouser_height=4 mm", "--set",
             "intruder.grouser_thickness=2 mm", "--speed", "5 cm/s", "--omega", "-3 rad/s",
             "--rft", table]  # fmt: skip
    deep = predict_json(*wheel, "--sinkage", "3 cm")
    same = predict_json(*wheel, "--depth", f"{0.03 - RADIUS} m")
    for key in ("drag", "lift", "torque"):
        assert deep[key] == pytest.approx(same[key], rel=1e-12)
    shallow = predict_json(*wheel, "--sinkage", "1 cm")
    smooth = predict_json("--shape", "wheel", "--set", f"intruder.diameter={2 * RADIUS}",
                          "--speed", "5 cm/s", "--omega", "-3 rad/s", "--rft", table,
                          "--sinkage", "1 cm")  # fmt: skip
    assert shallow["depth"] == smooth["depth"] == pytest.approx(0.01 - RADIUS, rel=1e-12)
    assert shallow["lift"] > smooth["lift"]  # the submerged grousers add leading faces
    assert np.isfinite(shallow["torque"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--shape", "plate", "--sinkage", "1 cm"], "--sinkage applies to intruder.shape"),
        (["--shape", "wheel", "--sinkage", "1 cm", "--depth", "1 cm"], "not both"),
        (["--shape", "wheel", "--sinkage", "-1 cm"], "--sinkage must be a depth > 0"),
    ],
)
def test_bad_sinkage_names_the_option(args: list[str], message: str) -> None:
    res = CliRunner().invoke(app, ["rft", "predict", "--generic", "900", "--speed", "5 cm/s",
                                   *args])  # fmt: skip
    assert res.exit_code != 0
    assert message in res.output
