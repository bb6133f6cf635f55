"""Fits: known coefficients come back from synthetic alpha tables; zeta and correlation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.rft.fit import compare_generic, fit_coefficients, fit_dynamic
from graindrag.rft.model import GENERIC, NAMES, alpha_xy, coefficient_vector

BETAS = np.deg2rad(np.arange(-90.0, 90.0, 15.0))
GAMMAS = np.deg2rad(np.arange(-180.0, 180.0, 30.0))


def synthetic(coef: np.ndarray, sigma: float = 0.0, seed: int = 0) -> xr.Dataset:
    """alpha tables of ``coef`` on the calibration grid, with Gaussian noise sigma."""
    b, g = np.meshgrid(BETAS, GAMMAS, indexing="ij")
    a = alpha_xy(coef, b, g)
    rng = np.random.default_rng(seed)
    noise = sigma * rng.standard_normal(a.shape)
    err = np.full(b.shape, sigma if sigma > 0 else np.nan)
    dims = ("beta", "gamma")
    return xr.Dataset(
        {
            "alpha_x": (dims, a[..., 0] + noise[..., 0]),
            "alpha_y": (dims, a[..., 1] + noise[..., 1]),
            "alpha_x_err": (dims, err),
            "alpha_y_err": (dims, err.copy()),
        },
        coords={"beta": BETAS, "gamma": GAMMAS},
    )


def test_exact_tables_give_back_every_coefficient() -> None:
    rng = np.random.default_rng(7)
    coef = rng.uniform(-300.0, 300.0, len(NAMES))
    fit = fit_coefficients(synthetic(coef), "full")
    # noise-free, well-conditioned 288 x 18 system: rounding only
    np.testing.assert_allclose(fit["coef"].values, coef, rtol=0, atol=1e-9)
    assert float(fit["rms_residual"]) < 1e-9


def test_noisy_tables_give_the_coefficients_within_their_errors() -> None:
    zeta, sigma = 900.0, 20.0
    coef = coefficient_vector({k: zeta * v for k, v in GENERIC.items()})
    pulls = []
    for seed in range(20):
        fit = fit_coefficients(synthetic(coef, sigma, seed), "generic")
        used = [NAMES.index(n) for n in GENERIC]
        pulls.append((fit["coef"].values[used] - coef[used]) / fit["coef_err"].values[used])
        assert float(fit["chi2_reduced"]) == pytest.approx(1.0, abs=0.35)
    pulls = np.array(pulls)
    # errors that are right make unit pulls: rms within 25% of 1 for 180 pulls
    assert np.sqrt(np.mean(pulls**2)) == pytest.approx(1.0, abs=0.25)
    assert np.max(np.abs(pulls)) < 5.0


def test_zeta_and_correlation_of_a_scaled_generic_medium() -> None:
    coef = coefficient_vector({k: 650.0 * v for k, v in GENERIC.items()})
    cmp = compare_generic(synthetic(coef))
    assert float(cmp["zeta"]) == pytest.approx(650.0, rel=1e-12)
    assert float(cmp["correlation"]) == pytest.approx(1.0, abs=1e-12)
    # a medium with another shape correlates less
    other = coef.copy()
    other[NAMES.index("B01")] *= -1.0
    assert float(compare_generic(synthetic(other))["correlation"]) < 0.9


def test_fit_dynamic_recovers_lambda() -> None:
    rng = np.random.default_rng(3)
    geom = rng.uniform(-1.0, 1.0, (12, 2))
    lam, err = fit_dynamic(1.7 * geom, geom)
    assert lam == pytest.approx(1.7, rel=1e-12)
    assert err == pytest.approx(0.0, abs=1e-12)
    assert all(math.isnan(v) for v in fit_dynamic(np.zeros((0, 2)), np.zeros((0, 2))))


def test_too_few_cells_is_a_clear_error() -> None:
    t = synthetic(np.ones(len(NAMES))).isel(beta=slice(0, 1), gamma=slice(0, 3))
    with pytest.raises(ValueError, match="needs more than 18"):
        fit_coefficients(t, "full")
    with pytest.raises(ValueError, match="basis"):
        fit_coefficients(t, "other")  # type: ignore[arg-type]


def test_cli_predict_generic_json() -> None:
    res = CliRunner().invoke(
        app,
        [
            "rft",
            "predict",
            "--shape",
            "ellipse",
            "--angle",
            "20 deg",
            "--depth",
            "5 cm",
            "--speed",
            "0.5 m/s",
            "--generic",
            "1000",
            "--json",
        ],  # fmt: skip
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    keys = {"drag", "lift", "drag_static", "drag_dynamic", "lift_static", "lift_dynamic"}
    assert keys <= set(out)
    assert out["drag"] == pytest.approx(out["drag_static"] + out["drag_dynamic"], rel=1e-12)
    assert out["drag"] > 0.0
    assert len(out["profile"]["phi"]) == len(out["profile"]["drag"]) == 36
    assert sum(out["profile"]["drag"]) == pytest.approx(out["drag"], rel=1e-9)


def test_cli_predict_bad_input() -> None:
    res = CliRunner().invoke(app, ["rft", "predict", "--shape", "circle", "--json"])
    assert res.exit_code == 2 and "--rft" in res.output
    res = CliRunner().invoke(app, ["rft", "predict", "--shape", "blob", "--generic", "1", "--json"])
    assert res.exit_code == 2 and "shape" in res.output
