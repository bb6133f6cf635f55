"""A leg rotating through the bed, DEM against RFT: the runs, the table and the figure of the
"A rotating leg" section of docs/motion.md.

    python docs/motion/leg.py [--runs DIR] [--seeds 0 1 2]

A plate of 3 cm x 3.4 mm (the leg) turns clockwise at 6 rad/s about its upper end (the hip),
held at the settled surface, from 70 deg in front of the vertical to 70 deg behind it: its
foot enters the bed ahead of the hip, sweeps backwards through the bottom of the stroke and
leaves behind it, as a C-leg's or a flipper's stroke does (Li, Zhang & Goldman, Science 2013).
The bed is the RFT calibration's quick bed (1,600 grains, 16 cm box), so the committed table
``docs/rft/rft-quick.nc`` applies as calibrated. RFT takes each sample's pose and velocity
(every element moving at v + omega x r) from the prescribed path. Runs go to DIR (default
``leg-runs``; a finished run is read back, not redone). Writes ``docs/motion/leg.json`` and
``docs/motion/leg.png``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

import graindrag
from graindrag.experiment import config_from_overrides
from graindrag.rft.integrate import predict
from graindrag.shapes import outline_from_config

HERE = Path(__file__).resolve().parent
TABLE = HERE.parent / "rft" / "rft-quick.nc"
LENGTH, THICK = 0.03, 0.0034
OMEGA = -6.0  # rad/s, clockwise
THETA0 = math.radians(70.0)  # the leg's start, from the downward vertical towards +x
SWEEP = 2.0 * THETA0  # to 70 deg behind the vertical
DURATION = SWEEP / abs(OMEGA)
HIP_X = 0.08


def leg_config(seed: int):
    """The rotating plate as a path-mode run: the reference point is the plate's centre,
    half a length from the hip along the leg; the rotate phase turns it about the hip."""
    half = 0.5 * LENGTH
    cx, depth = HIP_X + half * math.sin(THETA0), half * math.cos(THETA0)
    point = (-half * math.sin(THETA0), half * math.cos(THETA0))  # hip, from the centre
    return config_from_overrides(
        grains=1600, width=0.16, seed=seed, threads=1, shape="plate", depth=depth,
        speed=abs(OMEGA) * LENGTH,  # the foot's speed: the step and the sampling
        **{"intruder.length": LENGTH, "intruder.thickness": THICK,
           "intruder.angle_of_attack": THETA0 - 0.5 * math.pi, "drag.start_x": cx,
           "drag.motion": "path", "measure.transient": 0.0, "measure.cg": False,
           "drag.path": [{"kind": "rotate", "omega": OMEGA, "duration": DURATION,
                          "point": point}]},
    )  # fmt: skip


def rft_series(cfg, times: np.ndarray, surface: float, hip_y: float) -> dict[str, np.ndarray]:
    """RFT forces (N) and torque about the hip (N m, CCW) along the prescribed stroke."""
    table = xr.open_dataset(TABLE)
    half = 0.5 * LENGTH
    out = {k: np.empty(times.size) for k in ("fx", "fy", "torque_hip")}
    for k, t in enumerate(times):
        theta = THETA0 + OMEGA * t
        cfg_t = cfg.model_copy(update={"intruder": cfg.intruder.model_copy(
            update={"angle_of_attack": theta - 0.5 * math.pi})})  # fmt: skip
        outline = outline_from_config(cfg_t)
        rx, ry = half * math.sin(theta), -half * math.cos(theta)  # centre from the hip
        v = (-OMEGA * ry, OMEGA * rx)  # omega x r
        depth = surface - (hip_y + ry)
        res = predict(outline, depth, v, table, omega=OMEGA)
        speed = math.hypot(*v)
        ex, ey = v[0] / speed, v[1] / speed
        drag, lift = float(res["drag"]), float(res["lift"])
        fx, fy = -drag * ex - lift * ey, -drag * ey + lift * ex
        out["fx"][k], out["fy"][k] = fx, fy
        out["torque_hip"][k] = float(res["torque"]) + rx * fy - ry * fx
    return out


def dem_series(ds: xr.Dataset, hip: tuple[float, float]) -> dict[str, np.ndarray]:
    """The DEM's forces on the leg and their torque about the hip (N, N m, CCW)."""
    fx, fy = -ds["drag"].values, ds["lift"].values
    rx = ds["x_intruder"].values - hip[0]
    ry = ds["y_intruder"].values - hip[1]
    return {"fx": fx, "fy": fy, "torque_hip": ds["torque"].values + rx * fy - ry * fx}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("leg-runs"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args()
    args.runs.mkdir(parents=True, exist_ok=True)
    dem, cpu = [], 0.0
    for seed in args.seeds:
        cfg = leg_config(seed)
        res = graindrag.run(cfg, out=args.runs / f"leg-s{seed}.nc", cache=args.runs / "beds",
                            resume=True)  # fmt: skip
        ds, s = res.dataset, res.summary
        cpu += float(s.get("cpu_s", math.nan))
        surface = float(s["surface_height"])
        hip = (HIP_X, surface)
        dem.append(dem_series(ds, hip))
        times = ds["time"].values
    rft = rft_series(leg_config(args.seeds[0]), times, surface, surface)
    angle = np.degrees(THETA0 + OMEGA * times)
    mean = {k: np.mean([d[k] for d in dem], axis=0) for k in dem[0]}
    err = {k: np.std([d[k] for d in dem], axis=0, ddof=1) / math.sqrt(len(dem)) for k in dem[0]}
    # stroke integrals: impulse (N s) and the work the hip's torque does (J)
    dt = float(np.diff(times).mean())
    summary = {
        "seeds": args.seeds, "omega": OMEGA, "length": LENGTH, "sweep_deg": math.degrees(SWEEP),
        "dem_cpu_s": cpu,
        "impulse_x": {"dem": float(mean["fx"].sum() * dt), "rft": float(rft["fx"].sum() * dt)},
        "impulse_y": {"dem": float(mean["fy"].sum() * dt), "rft": float(rft["fy"].sum() * dt)},
        "work_hip": {"dem": float(-(mean["torque_hip"] * OMEGA).sum() * dt),
                     "rft": float(-(rft["torque_hip"] * OMEGA).sum() * dt)},
        "peak_fx": {"dem": float(np.max(np.abs(mean["fx"]))),
                    "rft": float(np.max(np.abs(rft["fx"])))},
        "series": {"angle_deg": angle.round(3).tolist(),
                   **{f"dem_{k}": v.round(6).tolist() for k, v in mean.items()},
                   **{f"dem_{k}_sem": v.round(6).tolist() for k, v in err.items()},
                   **{f"rft_{k}": v.round(6).tolist() for k, v in rft.items()}},
    }  # fmt: skip
    (HERE / "leg.json").write_text(json.dumps(summary, indent=1) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.3), constrained_layout=True)
    for ax, key, label in zip(axes, ("fx", "fy", "torque_hip"),
                              ("F_x (N)", "F_y (N)", "torque about the hip (N m)"), strict=True):
        ax.fill_between(angle, mean[key] - err[key], mean[key] + err[key], alpha=0.3)
        ax.plot(angle, mean[key], label=f"DEM ({len(dem)} seeds)")
        ax.plot(angle, rft[key], "--", label="RFT (rft-quick.nc)")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set(xlabel="leg angle from the vertical (deg, + ahead)", ylabel=label)
        ax.invert_xaxis()
    axes[0].legend(fontsize="small")
    fig.savefig(HERE / "leg.png", dpi=100)
    print(json.dumps({k: v for k, v in summary.items() if k != "series"}))


if __name__ == "__main__":
    main()
