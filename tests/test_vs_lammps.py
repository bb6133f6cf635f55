"""benchmarks/vs_lammps.py without LAMMPS: the mapping of the laws onto ``pair granular``
coefficients, and the error bars of its comparison.

The coefficient strings are read back and the LAMMPS formulas evaluated on them (hertz:
``k_n a delta`` with ``a = sqrt(R_eff delta)``; damping prefactor ``eta_n0 a m_eff``;
``mindlin_rescale``: ``k_t = k a``), which must give graindrag's law of the same row.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from graindrag.config import Contact, Numerics
from graindrag.kernels.contact import GRAIN_GRAIN, GRAIN_WALL, K_T0, K_T1, KAPPA, SIGMA, XGAMMA_T
from graindrag.simulation import Simulation
from graindrag.state import GrainState

R = 0.0015
M = 3.49e-5


def _module() -> ModuleType:
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "vs_lammps.py"
    spec = importlib.util.spec_from_file_location("vs_lammps", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["vs_lammps"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


VS = _module()


def _sim(**contact: object) -> Simulation:
    st = GrainState.from_arrays(np.array([0.05]), np.array([0.1]), np.array([R]), np.array([M]))
    return Simulation(st, dt=6.85e-6, contact=Contact(**contact), gravity=0.0, width=0.1,
                      numerics=Numerics(threads=1))  # fmt: skip


def _fields(text: str) -> dict[str, list[str]]:
    """``hertz a b damping viscoelastic tangential NAME c d e limit_damping`` by keyword."""
    words = text.split()
    out: dict[str, list[str]] = {}
    key = ""
    for w in words:
        if w in ("hertz", "damping", "tangential", "limit_damping"):
            key = w
            out[key] = []
        else:
            out[key].append(w)
    return out


@pytest.mark.parametrize("model", ["linear", "mindlin"])
def test_spring_coefficients_give_graindrags_law(model: str) -> None:
    """Normal force, tangential stiffness and damping of the LAMMPS coefficients equal
    graindrag's at a few overlaps, to round-off (the strings carry 17 digits: 1e-14)."""
    sim = VS.with_law(_sim(), "spring", model)
    reff, meff = R * 0.0017 / (R + 0.0017), M * 4.5e-5 / (M + 4.5e-5)
    f = _fields(VS.granular_coeffs(sim, GRAIN_GRAIN, reff, meff))
    kn, eta = (float(v) for v in f["hertz"])
    name, k, xg, mu = f["tangential"]
    assert name == ("linear_history" if model == "linear" else "mindlin_rescale")
    cp = sim.cp[GRAIN_GRAIN]
    for delta in (1e-6, 2e-5, 9e-5):
        a = math.sqrt(reff * delta)
        assert kn * a * delta == pytest.approx(cp[KAPPA] * delta**1.5, rel=1e-14)
        damp = eta * a * meff  # LAMMPS' damping prefactor: sigma sqrt(delta)
        assert damp == pytest.approx(cp[SIGMA] * math.sqrt(delta), rel=1e-14)
        kt = float(k) if model == "linear" else float(k) * a
        want = cp[K_T0] + cp[K_T1] * math.sqrt(delta)
        assert kt == pytest.approx(want, rel=1e-14)
        assert float(xg) * damp == pytest.approx(
            cp[XGAMMA_T] * cp[SIGMA] * math.sqrt(delta), rel=1e-14
        )
    assert float(mu) == sim.contact.mu_grain


def test_the_wall_row_and_the_paper_law_keep_their_mapping() -> None:
    """Walls take R_eff = r and the wall row; the paper's law stays linear_nohistory."""
    sim = _sim(mu_wall=0.3, tangential="spring", k_t=400.0)
    f = _fields(VS.granular_coeffs(sim, GRAIN_WALL, R, M))
    assert f["tangential"][0] == "linear_history"
    assert float(f["tangential"][1]) == 400.0
    assert float(f["tangential"][3]) == 0.3
    paper = _fields(VS.granular_coeffs(_sim(), GRAIN_GRAIN, R / 2, M / 2))
    assert paper["tangential"] == ["linear_nohistory", f"{VS.X_GAMMA_T:.6g}", "0.10000000000000001"]
    with pytest.raises(ValueError, match="regularized"):
        VS.granular_coeffs(_sim(tangential="regularized"), GRAIN_GRAIN, R / 2, M / 2)


def test_block_errors_are_the_scatter_of_the_block_means() -> None:
    """Four blocks whose means are 1, 2, 3, 4 (each block a constant plus a zero-mean wiggle):
    mean 2.5, error std(1, 2, 3, 4) / 2 = 0.6455 exactly."""
    wiggle = np.array([0.5, -0.5, 0.25, -0.25])
    series = np.concatenate([b + wiggle for b in (1.0, 2.0, 3.0, 4.0)])[:, None]
    mean, se = VS.block_stats(series, 4)
    assert mean[0] == pytest.approx(2.5, rel=1e-15)
    assert se[0] == pytest.approx(math.sqrt(5.0 / 3.0) / 2.0, rel=1e-14)


def test_dynamics_reports_drag_as_minus_fx_and_combines_errors() -> None:
    """Drag = -F_x; the relative difference's error is the two relative errors in
    quadrature; two replicas give the replicas' scatter as well."""
    ones = np.ones(10)
    gd = [np.column_stack([-2.0 * ones, 0.5 * ones, 3.0 * ones + np.arange(10) % 2])]
    lmp = [np.column_stack([-1.0 * ones + 0.1 * (np.arange(10) % 2), 0.5 * ones, 3.0 * ones])]
    out = VS.dynamics(gd, lmp, 5)
    assert out["drag_graindrag"] == 2.0 and out["drag_graindrag_se"] == 0.0
    assert out["drag_lammps"] == pytest.approx(0.95, rel=1e-14)
    assert out["drag_rel_diff"] == pytest.approx(2.0 / 0.95 - 1.0, rel=1e-14)
    assert out["lift_rel_diff"] == 0.0
    assert out["contacts_graindrag"] == 3.5 and out["contacts_graindrag_se"] == 0.0
    assert "drag_graindrag_se_replicas" not in out
    two = VS.dynamics(gd * 2, [lmp[0], lmp[0] + np.array([0.2, 0.0, 0.0])], 5)
    # LAMMPS drag means 0.95 and 0.75: scatter std / sqrt(2) = 0.1
    assert two["drag_lammps_se_replicas"] == pytest.approx(0.1, rel=1e-12)
    assert two["drag_graindrag_se_replicas"] == 0.0
