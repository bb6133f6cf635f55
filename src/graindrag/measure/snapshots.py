"""Configurations (positions, velocities, spins, contact forces) at chosen steps."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..kernels.layout import FX, FY, VX, VY, W, X, Y
from ..simulation import Simulation


class SnapshotRecorder:
    """Stores the grains in original-id order whenever the step is one of ``steps``."""

    def __init__(self, steps: list[int], t0: float) -> None:
        self.steps = set(int(s) for s in steps)
        self.t0 = t0
        self.records: list[dict[str, np.ndarray | float]] = []
        self.radius: np.ndarray | None = None

    def __call__(self, sim: Simulation) -> None:
        if sim.step not in self.steps:
            return
        order = np.argsort(sim.state.ids, kind="stable")
        d = sim.state.dyn[:, order]
        f = sim.frc[:, order]
        ix, iy = sim.intruder_position
        self.radius = sim.state.radius[order].copy()
        self.records.append(
            {
                "time": sim.time - self.t0,
                "ix": ix,
                "iy": iy,
                "x": d[X].copy(),
                "y": d[Y].copy(),
                "vx": d[VX].copy(),
                "vy": d[VY].copy(),
                "spin": d[W].copy(),
                "force": np.hypot(f[FX], f[FY]),
            }
        )

    def state_dict(self) -> dict[str, Any]:
        """The schedule and the configurations stored so far (for checkpoints)."""
        return {
            "steps": sorted(self.steps),
            "t0": self.t0,
            "records": [dict(r) for r in self.records],
            "radius": self.radius,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SnapshotRecorder:
        """The recorder :meth:`state_dict` describes."""
        rec = cls([int(s) for s in state["steps"]], state["t0"])
        rec.records = [dict(r) for r in state["records"]]
        rec.radius = None if state["radius"] is None else np.asarray(state["radius"])
        return rec

    def dataset(self) -> xr.Dataset:
        """Grain positions, velocities, spins and force magnitudes per stored snapshot."""
        if not self.records:
            return xr.Dataset()
        rec = self.records
        dims = ("snapshot", "grain")

        def stack(name: str) -> np.ndarray:
            return np.array([r[name] for r in rec])

        return xr.Dataset(
            {
                "snapshot_time": ("snapshot", stack("time"), {"units": "s"}),
                "snapshot_intruder_x": ("snapshot", stack("ix"), {"units": "m"}),
                "snapshot_intruder_y": ("snapshot", stack("iy"), {"units": "m"}),
                "grain_x": (dims, stack("x"), {"units": "m"}),
                "grain_y": (dims, stack("y"), {"units": "m"}),
                "grain_vx": (dims, stack("vx"), {"units": "m s-1"}),
                "grain_vy": (dims, stack("vy"), {"units": "m s-1"}),
                "grain_spin": (dims, stack("spin"), {"units": "rad s-1"}),
                "grain_force": (
                    dims,
                    stack("force"),
                    {"units": "N", "long_name": "|contact force|"},
                ),
                "grain_radius": ("grain", self.radius, {"units": "m"}),
            }
        )
