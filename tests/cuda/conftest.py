"""CUDA backend tests: run under numba's CUDA simulator unless a GPU run asks otherwise.

``NUMBA_ENABLE_CUDASIM`` must be set before ``numba.cuda`` is first imported; nothing else in
graindrag imports it, so setting it here (collection time) is early enough. The device check
(benchmarks/device_check.sh) sets ``NUMBA_ENABLE_CUDASIM=0`` to run the same tests on a GPU.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

pytest.importorskip("numba.cuda", reason="the cuda backend needs numba-cuda")

from graindrag import intruder as shapes  # noqa: E402
from graindrag.config import Contact, Grains, Numerics  # noqa: E402
from graindrag.simulation import Simulation  # noqa: E402
from graindrag.state import GrainState  # noqa: E402

_G = Grains()
R_S, R_L = 0.5 * _G.diameters[0], 0.5 * _G.diameters[1]
M_S, M_L = _G.masses


def outline(shape: str):
    """Small intruders of every primitive kind (arc, segments + arcs, ellipse, polygon)."""
    if shape == "circle":
        return shapes.circle(0.006)
    if shape == "half_circle":
        return shapes.half_circle(0.008)
    if shape == "ellipse":
        return shapes.ellipse(0.004, 0.002, 0.3)
    return shapes.polygon(np.array([[-0.003, -0.002], [0.003, -0.002], [0.0, 0.003]]))


def _on_ray(body, angle: float, gap: float) -> tuple[float, float]:
    """The point on the ray from the reference point at ``angle`` whose distance is ``gap``."""
    c, s = math.cos(angle), math.sin(angle)
    lo, hi = 0.0, 0.05
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if body.closest_point(mid * c, mid * s)[4] < gap:
            lo = mid
        else:
            hi = mid
    return lo * c, lo * s


def make_sim(
    seed: int,
    n: int = 36,
    shape: str | None = "circle",
    backend: str = "cuda",
    speed: float = 0.5,
    dt: float = 2e-6,
    contact: Contact | None = None,
    **numerics: object,
) -> Simulation:
    """A random, overlapping bidisperse packing in a 3 cm wide box, grains moving and spinning.

    Overlaps up to ~0.6 of a radius, random velocities (0.1 m/s) and spins: every branch of the
    contact law (loading, unloading, both friction directions) is hit.
    """
    rng = np.random.default_rng(seed)
    large = rng.random(n) < 0.5
    r = np.where(large, R_L, R_S)
    m = np.where(large, M_L, M_S)
    width = 0.03
    body = outline(shape) if shape else None
    centre = (0.015, 0.009)
    x = np.empty(n)
    y = np.empty(n)
    for i in range(n):  # random addition, centres >= 0.7 (r_i + r_j) apart
        touch = body is not None and i < 3  # the first three overlap the intruder by 0.3 r
        while True:
            if touch:
                xi, yi = _on_ray(body, rng.uniform(-math.pi, math.pi), 0.7 * r[i])
                xi += centre[0]
                yi += centre[1]
            else:
                xi = rng.uniform(0.6 * r[i], width - 0.6 * r[i])
                yi = rng.uniform(0.6 * r[i], 0.018)
            if np.any(np.hypot(x[:i] - xi, y[:i] - yi) < 0.7 * (r[:i] + r[i])):
                continue
            sd = body.closest_point(xi - centre[0], yi - centre[1])[4] if body else 1.0
            if not touch and sd < 0.6 * r[i]:
                continue
            x[i], y[i] = xi, yi
            break
    state = GrainState.from_arrays(
        x, y, r, m, rng.normal(0, 0.1, n), rng.normal(0, 0.1, n), rng.normal(0, 60.0, n)
    )
    opts = {"threads": 1, "max_overlap": 2.0, "backend": backend, **numerics}
    return Simulation(
        state,
        dt=dt,
        contact=contact,
        width=width,
        intruder=body,
        intruder_position=centre,
        intruder_velocity=(speed, 0.0),
        numerics=Numerics(**opts),
        profile_bins=12,
    )


@pytest.fixture(scope="session")
def sim_factory() -> Callable[..., Simulation]:
    return make_sim


def twin(sim: Simulation, backend: str) -> Simulation:
    """The same system (current state) on another backend."""
    num = sim.numerics.model_copy(update={"backend": backend})
    return Simulation(
        sim.state.copy(), dt=sim.dt, contact=sim.contact, gravity=sim.gravity, width=sim.width,
        intruder=sim.intruder, intruder_position=sim.intruder_position,
        intruder_velocity=(float(sim.ist[2]), float(sim.ist[3])), numerics=num,
        profile_bins=sim.prof.shape[0],
    )  # fmt: skip


@pytest.fixture(scope="session")
def twin_of() -> Callable[[Simulation, str], Simulation]:
    return twin
