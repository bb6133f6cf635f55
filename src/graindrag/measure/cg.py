"""Coarse-grained (CG) continuum fields around the intruder: density, momentum, stress.

:class:`CoarseGrainedField` is a recorder (:mod:`.protocol`). Every ``every``-th sample after
the transient it spreads the grains, their contacts and their contacts with the walls and the
intruder onto a grid (:func:`graindrag.kernels.coarse.cg_sample`) and keeps the running sums;
at the end :meth:`~CoarseGrainedField.dataset` turns the time averages into the ``cg_*``
variables of the result (:func:`graindrag.analysis.stress.derived_fields`).

Frames: ``"intruder"`` puts the grid's centre on the intruder's reference point at every
snapshot (velocities stay lab-frame); ``"lab"`` fixes it where the reference point was at the
first snapshot. The free-surface profile ``cg_surface_height(cg_x)`` comes from a second,
area-only grid: a band about the bed's surface height, at the same x as the main grid.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import xarray as xr

from ..analysis.stress import PRIMARY, derived_fields, surface_profile
from ..kernels import coarse
from ..kernels.layout import I_VX, I_VY, I_X, I_Y, INV_M, RAD
from ..simulation import Simulation

KINDS = {"lucy": coarse.LUCY, "gauss": coarse.GAUSS}


class CoarseGrainedField:
    """Time-averaged CG fields on a grid in the intruder's (or the lab) frame.

    ``window`` (x, y extent) and ``cell`` set the grid, ``width`` the CG width w (cut-off 2w
    for Lucy, 3w for the Gaussian), ``every`` the samples between snapshots. Snapshots before
    ``start_time`` (the transient) are skipped. ``surface`` (lab y of the bed's surface, or
    None) turns on the free-surface profile; ``grain_diameter`` and ``grain_density`` (2D,
    kg/m^2) enter the inertial number (default: the grains' mean diameter and their mass over
    their disk area, from the state at the first snapshot: any species or size distribution).
    """

    def __init__(
        self,
        window: tuple[float, float],
        cell: float,
        width: float,
        start_time: float,
        *,
        every: int = 1,
        kernel: str = "lucy",
        frame: Literal["intruder", "lab"] = "intruder",
        surface: float | None = None,
        grain_diameter: float | None = None,
        grain_density: float | None = None,
        gravity: float = 9.81,
    ) -> None:
        if kernel not in KINDS:
            raise ValueError(f"measure.cg_kernel must be one of {sorted(KINDS)}, got {kernel!r}")
        if not cell <= width:
            raise ValueError(
                f"measure.cg_cell ({cell:g} m) must be <= the CG width measure.cg_width "
                f"({width:g} m), so that every grain's kernel covers enough nodes"
            )
        self.nx = max(int(round(window[0] / cell)), 1)
        self.ny = max(int(round(window[1] / cell)), 1)
        self.cell = float(cell)
        self.width = float(width)
        self.kernel = kernel
        self.frame = frame
        self.gx0 = -0.5 * self.nx * cell
        self.gy0 = -0.5 * self.ny * cell
        self.start_time = float(start_time)
        self.every = int(every)
        self.surface = surface
        self.grain_diameter = math.nan if grain_diameter is None else float(grain_diameter)
        self.grain_density = math.nan if grain_density is None else float(grain_density)
        self.gravity = float(gravity)
        self.sums = np.zeros((coarse.N_CG, self.ny, self.nx))
        # the surface band: 6 cm below to 6 cm above the far-field surface
        self.band = int(round(0.12 / cell)) if surface is not None else 0
        self.area = np.zeros((1, self.band, self.nx))
        self.calls = 0
        self.samples = 0
        self.body_velocity = np.zeros(2)  # sum over snapshots of the intruder velocity
        self.lab_origin = np.full(2, np.nan)

    @property
    def cut(self) -> float:
        return coarse.CUTOFF[KINDS[self.kernel]] * self.width

    def __call__(self, sim: Simulation) -> None:
        if sim.time < self.start_time:
            return
        self.calls += 1
        if (self.calls - 1) % self.every:
            return
        a = sim.arrays()
        if not math.isfinite(self.grain_diameter):
            self.grain_diameter = float(2.0 * a.prop[RAD].mean())
        if not math.isfinite(self.grain_density):
            area = float(np.sum(math.pi * a.prop[RAD] ** 2))
            self.grain_density = float(np.sum(1.0 / a.prop[INV_M]) / area)
        ox, oy = float(a.ist[I_X]), float(a.ist[I_Y])
        if self.frame == "lab":
            if not np.isfinite(self.lab_origin[0]):
                self.lab_origin[:] = (ox, oy)
            ox, oy = float(self.lab_origin[0]), float(self.lab_origin[1])
        kind = KINDS[self.kernel]
        inv_w2 = 1.0 / self.width**2
        coarse.cg_sample(
            a.dyn, a.prop, a.frc, a.fz, a.cp, a.opt, a.par, a.prims, a.ist, ox, oy, self.gx0,
            self.gy0, self.cell, self.cut, kind, inv_w2, self.sums, a.ids, a.hkey, a.hval,
            a.hoff, a.bhist, a.bprims, a.boff, a.bist, a.breach,
        )  # fmt: skip
        if self.band:
            y_band = float(self.surface) - 0.5 * self.band * self.cell  # type: ignore[arg-type]
            coarse.cg_area(
                a.dyn, a.prop, ox + self.gx0, y_band, self.cell, self.cut, kind, inv_w2, self.area
            )
        self.body_velocity += (a.ist[I_VX], a.ist[I_VY])
        self.samples += 1

    _SCALARS = ("nx", "ny", "cell", "width", "kernel", "frame", "gx0", "gy0", "start_time",
                "every", "surface", "grain_diameter", "grain_density", "gravity", "band",
                "calls", "samples")  # fmt: skip
    _ARRAYS = ("sums", "area", "body_velocity", "lab_origin")

    def state_dict(self) -> dict[str, Any]:
        """The grid and the sums so far, as arrays and plain values (for checkpoints)."""
        out: dict[str, Any] = {k: getattr(self, k) for k in self._SCALARS}
        out.update({k: getattr(self, k).copy() for k in self._ARRAYS})
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> CoarseGrainedField:
        """The recorder :meth:`state_dict` describes."""
        nx, ny, cell = int(state["nx"]), int(state["ny"]), float(state["cell"])
        surface = state["surface"]
        field = cls(
            (nx * cell, ny * cell), cell, float(state["width"]), float(state["start_time"]),
            every=int(state["every"]), kernel=str(state["kernel"]), frame=state["frame"],
            surface=None if surface is None else float(surface),
            grain_diameter=float(state["grain_diameter"]),
            grain_density=float(state["grain_density"]), gravity=float(state["gravity"]),
        )  # fmt: skip
        for k in ("gx0", "gy0"):
            setattr(field, k, float(state[k]))
        field.band, field.calls, field.samples = (
            int(state[k]) for k in ("band", "calls", "samples")
        )
        for k in cls._ARRAYS:
            value = np.array(state[k], dtype=float)
            if value.shape != getattr(field, k).shape:
                raise ValueError(
                    f"CG state {k} has shape {value.shape}, not {getattr(field, k).shape}"
                )
            setattr(field, k, value)
        return field

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions ``(x, y)`` about the grid's centre (the reference point)."""
        x = self.gx0 + self.cell * (np.arange(self.nx) + 0.5)
        y = self.gy0 + self.cell * (np.arange(self.ny) + 0.5)
        return x, y

    def dataset(self) -> xr.Dataset:
        """The ``cg_*`` variables: time averages and the fields derived from them."""
        x, y = self.coordinates()
        n = max(self.samples, 1)
        # no snapshot (a travel shorter than the transient): no data, NaN rather than zeros
        mean = self.sums / n if self.samples else np.full_like(self.sums, np.nan)
        primary = {name: mean[row] for name, row in PRIMARY.items()}
        u = self.body_velocity / n
        ds = derived_fields(
            primary, x, y, self.grain_diameter, self.grain_density, body_velocity=(u[0], u[1])
        )
        if self.band:
            yb = (float(self.surface) - 0.5 * self.band * self.cell  # type: ignore[arg-type]
                  + self.cell * (np.arange(self.band) + 0.5))  # fmt: skip
            height = (
                surface_profile(self.area[0] / n, yb) if self.samples else np.full(self.nx, np.nan)
            )
            ds["cg_surface_height"] = (
                "cg_x",
                height,
                {
                    "units": "m",
                    "long_name": "free-surface height (lab y) above the intruder-frame x",
                },
            )
        ds.attrs.update(
            cg_samples=self.samples,
            cg_width=self.width,
            cg_cutoff=self.cut,
            cg_kernel=self.kernel,
            cg_frame=self.frame,
            cg_sampling="node values (cell centres), each deposit normalised on the node lattice",
            cg_body_vx=float(u[0]),
            cg_body_vy=float(u[1]),
            cg_gravity=self.gravity,
        )
        if self.frame == "lab":
            ds.attrs.update(
                cg_origin_x=float(self.lab_origin[0]), cg_origin_y=float(self.lab_origin[1])
            )
        return ds


def default_width(d_mean: float) -> float:
    """The CG width w when ``measure.cg_width`` is unset: one mean grain diameter."""
    return float(d_mean)
