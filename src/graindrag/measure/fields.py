"""Velocity and number-density fields on a grid in the intruder's frame."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..kernels.binning import bin_window
from ..simulation import Simulation


class FlowField:
    """Accumulates grain counts, velocities and areas in a window centred on the intruder.

    Samples taken before ``start_time`` (the transient) are skipped. Velocities are lab-frame
    means; subtract the intruder velocity for the co-moving frame.
    """

    def __init__(self, window: tuple[float, float], cell: float, start_time: float) -> None:
        self.nx = max(int(round(window[0] / cell)), 1)
        self.ny = max(int(round(window[1] / cell)), 1)
        self.cell = cell
        self.x0 = -0.5 * self.nx * cell
        self.y0 = -0.5 * self.ny * cell
        self.start_time = start_time
        self.count = np.zeros((self.ny, self.nx))
        self.svx = np.zeros_like(self.count)
        self.svy = np.zeros_like(self.count)
        self.sarea = np.zeros_like(self.count)
        self.samples = 0

    def __call__(self, sim: Simulation) -> None:
        if sim.time < self.start_time:
            return
        ix, iy = sim.intruder_position
        bin_window(
            sim.state.dyn,
            sim.state.prop,
            ix,
            iy,
            self.x0,
            self.y0,
            self.cell,
            self.count,
            self.svx,
            self.svy,
            self.sarea,
        )
        self.samples += 1

    _SCALARS = ("nx", "ny", "cell", "x0", "y0", "start_time", "samples")
    _ARRAYS = ("count", "svx", "svy", "sarea")

    def state_dict(self) -> dict[str, Any]:
        """The grid and the sums so far, as arrays and plain values (for checkpoints)."""
        out: dict[str, Any] = {k: getattr(self, k) for k in self._SCALARS}
        out.update({k: getattr(self, k).copy() for k in self._ARRAYS})
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> FlowField:
        """The field :meth:`state_dict` describes."""
        nx, ny, cell = int(state["nx"]), int(state["ny"]), float(state["cell"])
        field = cls((nx * cell, ny * cell), cell, float(state["start_time"]))
        for k in cls._SCALARS:
            setattr(field, k, state[k])
        field.nx, field.ny, field.samples = nx, ny, int(state["samples"])
        for k in cls._ARRAYS:
            value = np.array(state[k], dtype=float)
            if value.shape != (ny, nx):
                raise ValueError(f"flow-field state {k} has shape {value.shape}, not {(ny, nx)}")
            setattr(field, k, value)
        return field

    def dataset(self) -> xr.Dataset:
        """Number density, area fraction and mean velocities per cell (NaN where empty)."""
        cell_area = self.cell**2
        n = max(self.samples, 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            vx = np.where(self.count > 0, self.svx / self.count, np.nan)
            vy = np.where(self.count > 0, self.svy / self.count, np.nan)
        fx = self.x0 + self.cell * (np.arange(self.nx) + 0.5)
        fy = self.y0 + self.cell * (np.arange(self.ny) + 0.5)
        dims = ("field_y", "field_x")
        ds = xr.Dataset(
            {
                "field_number_density": (dims, self.count / (n * cell_area), {"units": "m-2"}),
                "field_area_fraction": (dims, self.sarea / (n * cell_area), {"units": "1"}),
                "field_vx": (dims, vx, {"units": "m s-1", "frame": "lab"}),
                "field_vy": (dims, vy, {"units": "m s-1", "frame": "lab"}),
            },
            coords={
                "field_x": ("field_x", fx, {"units": "m", "long_name": "x - x_intruder"}),
                "field_y": ("field_y", fy, {"units": "m", "long_name": "y - y_intruder"}),
            },
        )
        ds.attrs["field_samples"] = self.samples
        return ds
