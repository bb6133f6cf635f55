"""Fixed short runs of the CPU engine whose final arrays are pinned bit for bit.

:func:`run_case` builds a small bed (a jittered lattice of the paper's two grain species
resting in a box under gravity), puts an intruder in it and advances it over several
:meth:`~graindrag.simulation.Simulation.run` calls. The cases cover both friction models, the
clamp, one and two threads, a rotated spinning outline, a responding motion mode and the
frozen far field. ``tests/test_engine_golden.py`` compares each case with the arrays that
``python tests/engine_golden.py`` recorded in ``tests/data/engine_golden.npz``: a refactoring
of the kernels must leave every one of them bitwise unchanged.

Only public names that have long been stable are used, so the recording can be redone with
an older checkout on ``PYTHONPATH``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from graindrag import intruder as shapes
from graindrag.config import Contact, Grains, Numerics
from graindrag.intruder import Outline
from graindrag.motion import Motion
from graindrag.simulation import Simulation
from graindrag.state import GrainState

GOLDEN = Path(__file__).parent / "data" / "engine_golden.npz"
#: The arrays of a case that are compared (all of the engine's outputs).
FIELDS = ("dyn", "prop", "ids", "frc", "ist", "acc", "faces", "prof", "stats", "diag")
_STATE = ("dyn", "prop", "ids")  # held by sim.state, the rest by the Simulation
CASES = ("coulomb_t1", "regularized_t2", "force_t1", "frozen_t2")
DT = 2e-6


def _bed(
    nx: int, ny: int, seed: int, body: Outline, at: tuple[float, float]
) -> tuple[GrainState, float]:
    """A jittered triangular lattice of both species resting on the floor, less the grains
    that would touch ``body`` placed at ``at``; and the box width."""
    g = Grains()
    rng = np.random.default_rng(seed)
    a = 1.02 * g.diameters[1]
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = (i + 0.5 + 0.5 * (j % 2)).ravel() * a + rng.uniform(-0.02, 0.02, nx * ny) * a
    y = (0.5 + j.ravel() * math.sqrt(3.0) / 2.0) * a
    large = rng.random(nx * ny) < 0.5
    r = np.where(large, 0.5 * g.diameters[1], 0.5 * g.diameters[0])
    m = np.where(large, g.masses[1], g.masses[0])
    n = nx * ny
    vx, vy, w = rng.normal(0, 0.02, n), rng.normal(0, 0.02, n), rng.normal(0, 5.0, n)
    keep = np.array([body.closest_point(x[k] - at[0], y[k] - at[1])[4] > 1.05 * r[k]
                     for k in range(n)])  # fmt: skip
    state = GrainState.from_arrays(x[keep], y[keep], r[keep], m[keep], vx[keep], vy[keep], w[keep])
    return state, (nx + 1.0) * a


def make_case(name: str) -> Simulation:
    """The simulation of case ``name`` (one of :data:`CASES`) at step 0."""
    if name == "coulomb_t1":
        body, at = shapes.circle(0.012), (0.012, 0.03)
        state, width = _bed(12, 14, 1, body, at)
        return Simulation(
            state, dt=DT, width=width, intruder=body, intruder_position=at,
            intruder_velocity=(0.5, 0.0), numerics=Numerics(threads=1), profile_bins=12,
        )  # fmt: skip
    if name == "regularized_t2":
        body, at = shapes.ellipse(0.006, 0.003, 0.3), (0.015, 0.03)
        state, width = _bed(12, 14, 2, body, at)
        contact = Contact(friction="regularized", gamma_t=0.01, clamp_attractive=False)
        return Simulation(
            state, dt=DT, contact=contact, width=width, intruder=body, intruder_position=at,
            intruder_velocity=(0.4, -0.1), numerics=Numerics(threads=2), profile_bins=12,
            intruder_angle=0.3, intruder_spin=20.0,
        )  # fmt: skip
    if name == "force_t1":
        body, at = shapes.half_circle(0.014), (0.014, 0.03)
        state, width = _bed(12, 14, 3, body, at)
        motion = Motion(
            mode="force", mass=0.005, inertia=math.inf, force=(0.4, 0.0),
            locks=frozenset({"y", "rotation"}),
        )  # fmt: skip
        return Simulation(
            state, dt=DT, width=width, intruder=body, intruder_position=at,
            intruder_velocity=(0.2, 0.0),
            numerics=Numerics(threads=1), profile_bins=12, motion=motion,
        )  # fmt: skip
    if name == "frozen_t2":
        body = shapes.polygon(np.array([[-0.004, -0.003], [0.004, -0.003], [0.0, 0.004]]))
        at = (0.02, 0.022)
        state, width = _bed(30, 10, 4, body, at)
        numerics = Numerics(
            threads=2, far_field="frozen", frozen_radius=0.025, freeze_interval=2e-4,
            freeze_speed=0.2,
        )  # fmt: skip
        return Simulation(
            state, dt=DT, width=width, intruder=body, intruder_position=at,
            intruder_velocity=(0.5, 0.0), numerics=numerics, profile_bins=12,
        )  # fmt: skip
    raise ValueError(f"unknown case {name!r}")


def run_case(name: str) -> dict[str, np.ndarray]:
    """Case ``name`` after 2,500 steps in three calls of unequal length; its arrays."""
    sim = make_case(name)
    for steps in (700, 1, 1799):
        sim.run(steps)
    out = {f: np.array(getattr(sim.state if f in _STATE else sim, f)) for f in FIELDS}
    out["step"] = np.array(sim.step)
    return out


def platform() -> str:
    """What the bits depend on besides the code: the CPU model LLVM compiles for and the
    Numba version (the pair loop lets LLVM contract and vectorise)."""
    import llvmlite.binding as llvm
    import numba

    return f"{llvm.get_host_cpu_name()} numba {numba.__version__}"


def record(path: Path = GOLDEN) -> None:
    """Run every case and write the arrays to ``path`` (keys ``case/field``)."""
    data: dict[str, np.ndarray] = {"platform": np.array(platform())}
    for name in CASES:
        for key, value in run_case(name).items():
            data[f"{name}/{key}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)


if __name__ == "__main__":
    record(Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
