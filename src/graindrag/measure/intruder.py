"""Drag, lift, contact numbers, per-face and angular profiles on the intruder, per sample."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..kernels.layout import (
    A_FX,
    A_FX_BOT,
    A_FX_TOP,
    A_FY,
    A_FY_BOT,
    A_FY_TOP,
    A_N,
    A_N_BOT,
    A_N_TOP,
    A_STEPS,
    A_TQ,
    P_FX,
    P_FY,
    P_N,
)
from ..simulation import Simulation


class IntruderRecorder:
    """Interval means of the intruder accumulators (every step counts, none is skipped).

    Each call takes the sums the engine accumulated since the last call and divides them by
    the number of steps, so a sample is the mean over its interval, not a snapshot.
    """

    def __init__(
        self, face_names: tuple[str, ...], bins: int, t0: float, x0: float, y0: float = 0.0
    ) -> None:
        self.face_names = face_names
        self.bins = bins
        self.t0 = t0
        self.x0 = x0
        self.y0 = y0
        self.pose: list[tuple[float, ...]] = []  # x, y, angle, vx, vy, omega at the sample
        self.time: list[float] = []
        self.disp: list[float] = []
        self.totals: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.prof: list[np.ndarray] = []

    def __call__(self, sim: Simulation) -> None:
        acc, faces, prof = sim.take_intruder_sums()
        steps = acc[A_STEPS]
        if steps <= 0:
            return
        self.time.append(sim.time - self.t0)
        x, y = sim.intruder_position
        self.disp.append(x - self.x0)
        self.pose.append((x, y, sim.intruder_angle, *sim.intruder_velocity))
        self.totals.append(acc / steps)
        self.faces.append(faces / steps)
        self.prof.append(prof / steps)

    @property
    def samples(self) -> int:
        return len(self.time)

    def state_dict(self) -> dict[str, Any]:
        """Everything recorded so far, as arrays and plain values (for checkpoints)."""
        return {
            "face_names": list(self.face_names),
            "bins": self.bins,
            "t0": self.t0,
            "x0": self.x0,
            "y0": self.y0,
            "pose": np.array(self.pose, dtype=float).reshape(-1, 6),
            "time": np.array(self.time, dtype=float),
            "disp": np.array(self.disp, dtype=float),
            "totals": np.array(self.totals, dtype=float).reshape(-1, A_STEPS + 1),
            "faces": np.array(self.faces, dtype=float).reshape(-1, len(self.face_names), 3),
            "prof": np.array(self.prof, dtype=float).reshape(-1, self.bins, 3),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> IntruderRecorder:
        """The recorder :meth:`state_dict` describes."""
        rec = cls(
            tuple(state["face_names"]), int(state["bins"]), state["t0"], state["x0"],
            state.get("y0", 0.0),
        )  # fmt: skip
        rec.pose = [tuple(float(v) for v in row) for row in state.get("pose", [])]
        rec.time = [float(v) for v in state["time"]]
        rec.disp = [float(v) for v in state["disp"]]
        rec.totals = list(np.array(state["totals"], dtype=float))
        rec.faces = list(np.array(state["faces"], dtype=float))
        rec.prof = list(np.array(state["prof"], dtype=float))
        return rec

    def dataset(self) -> xr.Dataset:
        """Time series, face and angular profile variables (drag = -F_x, lift = F_y)."""
        tot = np.array(self.totals).reshape(-1, A_STEPS + 1)
        faces = np.array(self.faces).reshape(-1, len(self.face_names), 3)
        prof = np.array(self.prof).reshape(-1, self.bins, 3)
        pose = np.array(self.pose, dtype=float).reshape(-1, 6)
        t = np.array(self.time)
        # interval-mean speed: distance between successive samples over their time
        px = np.concatenate([[self.x0], pose[:, 0]])
        py = np.concatenate([[self.y0], pose[:, 1]])
        pt = np.concatenate([[0.0], t])
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.hypot(np.diff(px), np.diff(py)) / np.diff(pt)
        edges = np.linspace(-np.pi, np.pi, self.bins + 1)
        phi = 0.5 * (edges[1:] + edges[:-1])
        force = {"units": "N"}
        count = {"units": "1"}

        def series(values: np.ndarray, attrs: dict, long_name: str) -> tuple:
            return ("time", values, {**attrs, "long_name": long_name})

        ds = xr.Dataset(
            {
                "displacement": series(np.array(self.disp), {"units": "m"}, "intruder travel"),
                "drag": series(-tot[:, A_FX], force, "drag (force opposite to V)"),
                "lift": series(tot[:, A_FY], force, "lift (vertical force, up > 0)"),
                "drag_top": series(-tot[:, A_FX_TOP], force, "drag on the top half"),
                "drag_bottom": series(-tot[:, A_FX_BOT], force, "drag on the bottom half"),
                "lift_top": series(tot[:, A_FY_TOP], force, "lift on the top half"),
                "lift_bottom": series(tot[:, A_FY_BOT], force, "lift on the bottom half"),
                "contacts": series(tot[:, A_N], count, "grain contacts"),
                "contacts_top": series(tot[:, A_N_TOP], count, "contacts on the top half"),
                "contacts_bottom": series(tot[:, A_N_BOT], count, "contacts, bottom half"),
                "torque": series(tot[:, A_TQ], {"units": "N m"}, "torque about ref. point"),
                "speed": series(speed, {"units": "m s-1"}, "interval-mean intruder speed"),
                "x_intruder": series(pose[:, 0], {"units": "m"}, "intruder x"),
                "y_intruder": series(pose[:, 1], {"units": "m"}, "intruder y"),
                "angle": series(pose[:, 2], {"units": "rad"}, "intruder angle, CCW"),
                "vx_intruder": series(pose[:, 3], {"units": "m s-1"}, "intruder vx"),
                "vy_intruder": series(pose[:, 4], {"units": "m s-1"}, "intruder vy"),
                "omega": series(pose[:, 5], {"units": "rad s-1"}, "intruder angular velocity"),
                "face_drag": (("time", "face"), -faces[:, :, P_FX], force),
                "face_lift": (("time", "face"), faces[:, :, P_FY], force),
                "face_contacts": (("time", "face"), faces[:, :, P_N], count),
                "profile_drag": (("time", "phi"), -prof[:, :, P_FX], force),
                "profile_lift": (("time", "phi"), prof[:, :, P_FY], force),
                "profile_contacts": (("time", "phi"), prof[:, :, P_N], count),
            },
            coords={
                "time": ("time", np.array(self.time), {"units": "s"}),
                "face": ("face", list(self.face_names)),
                "phi": ("phi", phi, {"units": "rad", "long_name": "angle from leading point"}),
            },
        )
        ds["phi"].attrs["edges"] = edges
        return ds
