"""The arrays of one system of grains (structure of arrays, see :mod:`kernels.layout`).

Grains are re-sorted in memory by the neighbour-list rebuilds; ``ids`` keeps each grain's
original number so outputs can be put back in a stable order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels.layout import INV_I, INV_M, N_DYN, N_PROP, RAD, VX, VY, W, X, Y


@dataclass
class GrainState:
    """Positions, velocities, spins and per-grain constants of N disks (SI)."""

    dyn: np.ndarray  # (N_DYN, N)
    prop: np.ndarray  # (N_PROP, N)
    ids: np.ndarray  # (N,) int64

    @classmethod
    def from_arrays(
        cls,
        x: np.ndarray,
        y: np.ndarray,
        radius: np.ndarray,
        mass: np.ndarray,
        vx: np.ndarray | None = None,
        vy: np.ndarray | None = None,
        spin: np.ndarray | None = None,
    ) -> GrainState:
        """Build a state; inertia is the solid disk's, I = m d^2 / 8 = m r^2 / 2."""
        n = len(x)
        arrays = {"x": x, "y": y, "radius": radius, "mass": mass}
        for name, arr in arrays.items():
            a = np.asarray(arr, dtype=float)
            if a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} contains NaN or infinite values")
        radius = np.asarray(radius, dtype=float)
        mass = np.asarray(mass, dtype=float)
        if n == 0:
            raise ValueError("a state needs at least one grain")
        if np.any(radius <= 0):
            raise ValueError(f"radius must be > 0 m, got min {radius.min():g}")
        if np.any(mass <= 0):
            raise ValueError(f"mass must be > 0 kg, got min {mass.min():g}")
        dyn = np.zeros((N_DYN, n))
        dyn[X] = x
        dyn[Y] = y
        for row, given, name in ((VX, vx, "vx"), (VY, vy, "vy"), (W, spin, "spin")):
            if given is not None:
                a = np.asarray(given, dtype=float)
                if a.shape != (n,) or not np.all(np.isfinite(a)):
                    raise ValueError(f"{name} must be {n} finite values")
                dyn[row] = a
        prop = np.empty((N_PROP, n))
        prop[RAD] = radius
        prop[INV_M] = 1.0 / mass
        prop[INV_I] = 2.0 / (mass * radius**2)
        return cls(dyn=dyn, prop=prop, ids=np.arange(n, dtype=np.int64))

    @property
    def n(self) -> int:
        return self.dyn.shape[1]

    @property
    def radius(self) -> np.ndarray:
        return self.prop[RAD]

    @property
    def mass(self) -> np.ndarray:
        return 1.0 / self.prop[INV_M]

    @property
    def inertia(self) -> np.ndarray:
        return 1.0 / self.prop[INV_I]

    def copy(self) -> GrainState:
        return GrainState(self.dyn.copy(), self.prop.copy(), self.ids.copy())

    def ordered(self) -> GrainState:
        """A copy with grains in original-id order (stable output)."""
        order = np.argsort(self.ids, kind="stable")
        return GrainState(self.dyn[:, order].copy(), self.prop[:, order].copy(), self.ids[order])

    def subset(self, keep: np.ndarray) -> GrainState:
        """A copy of the grains where ``keep`` (in memory order) is true, renumbered 0..n-1."""
        idx = np.flatnonzero(np.asarray(keep, dtype=bool))
        idx = idx[np.argsort(self.ids[idx], kind="stable")]
        return GrainState(
            self.dyn[:, idx].copy(), self.prop[:, idx].copy(), np.arange(idx.size, dtype=np.int64)
        )

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy."""
        m = self.mass
        v2 = self.dyn[VX] ** 2 + self.dyn[VY] ** 2
        return float(0.5 * np.sum(m * v2) + 0.5 * np.sum(self.inertia * self.dyn[W] ** 2))

    def momentum(self) -> np.ndarray:
        m = self.mass
        return np.array([np.sum(m * self.dyn[VX]), np.sum(m * self.dyn[VY])])
