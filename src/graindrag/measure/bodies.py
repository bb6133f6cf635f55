"""Forces, torques, contacts, poses and angular profiles of the further bodies, per sample.

The first body (the intruder) is :class:`~graindrag.measure.IntruderRecorder`'s; this
recorder takes the accumulators of bodies 1, 2 ... (:meth:`Simulation.take_body_sums`) in
the same way: each sample is the mean over its interval, every step counted. Its variables
are on a ``body`` dimension; the drag protocol puts the intruder in front of them as body 0
(:func:`graindrag.experiment.results.body_variables`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..kernels.layout import A_FX, A_FY, A_N, A_STEPS, A_TQ, P_FX, P_FY, P_N
from ..simulation import Simulation

#: The per-sample values of each body, in the order of ``rows``.
_ROWS = ("fx", "fy", "torque", "contacts", "x", "y", "angle", "vx", "vy", "omega")


class BodiesRecorder:
    """Interval means of the accumulators of bodies ``1..count`` and their poses."""

    def __init__(self, count: int, bins: int, t0: float) -> None:
        self.count = count
        self.bins = bins
        self.t0 = t0
        self.time: list[float] = []
        self.rows: list[np.ndarray] = []  # (count, len(_ROWS)) per sample
        self.prof: list[np.ndarray] = []  # (count, bins, 3) per sample

    def __call__(self, sim: Simulation) -> None:
        rows = np.empty((self.count, len(_ROWS)))
        prof = np.empty((self.count, self.bins, 3))
        for k in range(self.count):
            acc, _, p = sim.take_body_sums(k + 1)
            steps = acc[A_STEPS]
            if steps <= 0:
                return  # nothing accumulated (all bodies step together)
            rows[k, :4] = acc[[A_FX, A_FY, A_TQ, A_N]] / steps
            rows[k, 4:] = sim.body_pose(k + 1)
            prof[k] = p / steps
        self.time.append(sim.time - self.t0)
        self.rows.append(rows)
        self.prof.append(prof)

    @property
    def samples(self) -> int:
        return len(self.time)

    def state_dict(self) -> dict[str, Any]:
        """Everything recorded so far, as arrays and plain values (for checkpoints)."""
        return {
            "count": self.count,
            "bins": self.bins,
            "t0": self.t0,
            "time": np.array(self.time, dtype=float),
            "rows": np.array(self.rows, dtype=float).reshape(-1, self.count, len(_ROWS)),
            "prof": np.array(self.prof, dtype=float).reshape(-1, self.count, self.bins, 3),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> BodiesRecorder:
        """The recorder :meth:`state_dict` describes."""
        rec = cls(int(state["count"]), int(state["bins"]), float(state["t0"]))
        rec.time = [float(v) for v in state["time"]]
        rec.rows = list(np.array(state["rows"], dtype=float))
        rec.prof = list(np.array(state["prof"], dtype=float))
        return rec

    def dataset(self) -> xr.Dataset:
        """``body_<row>`` on (body, time) and ``body_profile_<fx|fy|contacts>`` on (body,
        time, phi), for bodies 1..count (forces: of the grains on the body, N; torque about
        its reference point, CCW)."""
        rows = np.array(self.rows, dtype=float).reshape(-1, self.count, len(_ROWS))
        prof = np.array(self.prof, dtype=float).reshape(-1, self.count, self.bins, 3)
        units = {"fx": "N", "fy": "N", "torque": "N m", "contacts": "1", "x": "m", "y": "m",
                 "angle": "rad", "vx": "m s-1", "vy": "m s-1", "omega": "rad s-1"}  # fmt: skip
        data: dict[str, Any] = {
            f"body_{name}": (("body", "time"), rows[:, :, j].T, {"units": units[name]})
            for j, name in enumerate(_ROWS)
        }
        for j, name in ((P_FX, "fx"), (P_FY, "fy"), (P_N, "contacts")):
            unit = "1" if name == "contacts" else "N"
            data[f"body_profile_{name}"] = (
                ("body", "time", "phi"), prof[:, :, :, j].transpose(1, 0, 2), {"units": unit}
            )  # fmt: skip
        return xr.Dataset(
            data,
            coords={
                "time": ("time", np.array(self.time), {"units": "s"}),
                "body": ("body", np.arange(1, self.count + 1)),
            },
        )
