"""The backend registry (graindrag.backend) and the engines' one-argument system view."""

from __future__ import annotations

from typing import get_args

import numpy as np
import pytest

from graindrag import backend
from graindrag.config import Numerics
from graindrag.kernels import engine
from graindrag.kernels.system import SystemArrays
from graindrag.simulation import Simulation
from graindrag.state import GrainState


def test_names_come_from_the_registry() -> None:
    assert backend.BACKENDS == tuple(backend.REGISTRY) == ("cpu", "cuda")
    assert get_args(backend.BackendName) == backend.BACKENDS
    # the configuration accepts exactly the registered names
    assert set(get_args(Numerics.model_fields["backend"].annotation)) == set(backend.BACKENDS)
    text = backend.describe()
    for spec in backend.REGISTRY.values():
        assert f"{spec.name} ({spec.description})" in text


def test_cpu_engine_is_the_numba_step_loop() -> None:
    assert backend.engine_for(Numerics()) is engine.advance
    assert backend.available()["cpu"] is None


def test_cuda_refuses_the_frozen_far_field_before_looking_for_a_gpu() -> None:
    numerics = Numerics(backend="cuda", far_field="frozen")
    with pytest.raises(ValueError, match="far_field='frozen' is not available"):
        backend.engine_for(numerics)


def test_unknown_backend_is_refused() -> None:
    numerics = Numerics().model_copy(update={"backend": "tpu"})  # bypasses validation
    with pytest.raises(ValueError, match="must be one of cpu, cuda"):
        backend.engine_for(numerics)


def test_arrays_are_the_simulations_own() -> None:
    state = GrainState.from_arrays(
        np.array([0.01, 0.02]), np.array([0.002, 0.002]), np.full(2, 0.0015), np.full(2, 3e-5)
    )
    sim = Simulation(state, dt=1e-6, width=0.03)
    st = sim.arrays()
    assert isinstance(st, SystemArrays)
    assert st.dyn is sim.state.dyn and st.ids is sim.state.ids and st.gr is sim.rows
    for name in SystemArrays._fields:
        if name not in ("dyn", "prop", "ids", "gr"):
            assert getattr(st, name) is getattr(sim, name), name
