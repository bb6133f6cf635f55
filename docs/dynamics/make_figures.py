"""Regenerate the figures and numbers of docs/dynamics.md (responding intruders).

    PYTHONPATH=src NUMBA_NUM_THREADS=1 python docs/dynamics/make_figures.py \
        [--plot-only | --spring-only]

One small bed for everything: 3,000 grains in a 24 cm wide box (seed 1, ~12 cm deep), a
1-inch steel disk (default mass convention of graindrag.motion, 8.5 g) 2.5 cm deep. Runs:
velocity-driven drag at six speeds, force-driven at five loads, a spring-driven run at
2 cm/s, impacts at six speeds, a free-rotation drag of an ellipse. Results go to
``results.json`` beside this script (the figures are drawn from it).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq, least_squares  # noqa: E402

from graindrag.experiment import config_from_overrides, run  # noqa: E402
from graindrag.impact import impact  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"
BED = {"grains": 3000, "width": 0.24, "seed": 1, "threads": 1, "depth": 0.025, "travel": 0.15}
SPEEDS = [0.1, 0.2, 0.4, 0.7, 1.0, 1.5]
IMPACT_SPEEDS = [0.25, 0.5, 1.0, 1.5, 2.0, 3.0]
SPRING = {"k": 5.0, "speed": 0.02, "travel": 0.18, "sample": 1e-3}
G = 9.81


def _keys(s: dict, names: tuple[str, ...]) -> dict:
    return {k: s[k] for k in names}


def spring_run() -> dict:
    """The spring-driven run: its spring force and speed series."""
    spring = {"drag.motion": "spring", "drag.spring_k": SPRING["k"]}
    sample = {"measure.sample_interval": SPRING["sample"], "measure.transient": 0.01}
    r = run(**{**BED, "travel": SPRING["travel"]}, speed=SPRING["speed"], **spring, **sample)
    ds_ = r.dataset
    t = ds_["time"].values
    x = ds_["x_intruder"].values
    x0 = float(x[0] - ds_["displacement"].values[0])
    return {
        **SPRING,
        "time": t.tolist(),
        "spring_force": (SPRING["k"] * (x0 + SPRING["speed"] * t - x)).tolist(),
        "speed_series": ds_["speed"].values.tolist(),
        "speed_mean": r.summary["speed_mean"],
        "dt": r.summary["dt"],
        "cpu_s": r.summary["cpu_s"],
    }


def compute() -> dict:
    out: dict = {"bed": BED, "velocity": [], "force": [], "impact": []}
    t0 = time.time()
    for v in SPEEDS:
        s = run(**BED, speed=v).summary
        out["velocity"].append(_keys(s, ("speed", "drag_mean", "drag_sem", "grains", "steps")))
        print("velocity", v, s["drag_mean"], s["drag_sem"], f"{time.time() - t0:.0f}s", flush=True)
    vs = np.array([r["speed"] for r in out["velocity"]])
    ds = np.array([r["drag_mean"] for r in out["velocity"]])
    for f in np.linspace(np.interp(0.2, vs, ds), np.interp(1.5, vs, ds), 5):
        hint = float(np.interp(f, ds, vs))
        mode = {"drag.motion": "force", "drag.force": float(f)}
        s = run(**BED, speed=hint, **mode).summary
        row = _keys(s, ("speed_mean", "speed_sem", "drag_mean", "drag_sem", "samples_averaged"))
        out["force"].append({"force": float(f), **row})
        print("force", f, s["speed_mean"], s["speed_sem"], f"{time.time() - t0:.0f}s", flush=True)
    out["spring"] = spring_run()
    print("spring", out["spring"]["speed_mean"], f"{time.time() - t0:.0f}s", flush=True)
    cfg = config_from_overrides(**{k: v for k, v in BED.items() if k != "depth"})
    for v in IMPACT_SPEEDS:
        s = impact(cfg, speed=v).summary
        out.setdefault("impact_grains", s["grains"])
        keys = ("penetration", "stop_time", "impact_speed", "at_rest", "intruder_mass")
        out["impact"].append({"speed": v, **_keys(s, keys)})
        print("impact", v, s["penetration"], s["stop_time"], f"{time.time() - t0:.0f}s", flush=True)
    rot = {
        "shape": "ellipse",
        "intruder.angle_of_attack": 0.5,
        "drag.lock": "x,y",
        "measure.transient": 0.01,
    }
    r = run(**BED, speed=0.3, **rot)
    ds_ = r.dataset
    out["rotation"] = {
        "speed": 0.3,
        "angle_of_attack": 0.5,
        "time": ds_["time"].values.tolist(),
        "angle": ds_["angle"].values.tolist(),
        "omega": ds_["omega"].values.tolist(),
        "torque": ds_["torque"].values.tolist(),
        "drag": ds_["drag"].values.tolist(),
        "torque_mean": r.summary["torque_mean"],
        "inertia": r.summary["intruder_inertia"],
    }
    print("rotation", r.summary["torque_mean"], f"{time.time() - t0:.0f}s", flush=True)
    out["cpu_wall_s"] = time.time() - t0
    return out


def kd_depth(v0: float, d1: float, k_over_m: float) -> float:
    """Stopping depth of m z'' = m g - m v^2/d1 - k z (z down) from v0 at z = 0.

    With u = v^2: du/dz = 2 g - 2 u / d1 - 2 (k/m) z, so
    u(z) = (v0^2 - a) exp(-2 z / d1) + a + b z with b = -(k/m) d1, a = d1 (g - b / 2).
    """
    b = -k_over_m * d1
    a = d1 * (G - 0.5 * b)

    def u(z: float) -> float:
        return (v0 * v0 - a) * math.exp(-2.0 * z / d1) + a + b * z

    hi = 1e-3
    while u(hi) > 0.0:
        hi *= 2.0
        if hi > 10.0:
            return math.nan
    return brentq(u, 0.0, hi)


def kd_fit(rows: list[dict]) -> dict:
    v = np.array([r["impact_speed"] for r in rows])
    z = np.array([r["penetration"] for r in rows])

    def resid(p: np.ndarray) -> np.ndarray:
        return np.array([kd_depth(vi, math.exp(p[0]), math.exp(p[1])) for vi in v]) - z

    fit = least_squares(resid, x0=np.log([0.02, 500.0]))
    d1, k_m = np.exp(fit.x)
    mass = rows[0]["intruder_mass"]
    return {"d1": float(d1), "k_over_m": float(k_m), "k": float(k_m * mass), "mass": mass,
            "rms": float(np.sqrt(np.mean(fit.fun**2)))}  # fmt: skip


def force_drops(f: np.ndarray, floor: float) -> np.ndarray:
    """Sizes of the monotone decreasing runs of ``f`` (max to next min) above ``floor``."""
    drops = []
    i = 0
    n = f.size
    while i < n - 1:
        if f[i + 1] < f[i]:
            j = i
            while j < n - 1 and f[j + 1] < f[j]:
                j += 1
            if f[i] - f[j] > floor:
                drops.append(f[i] - f[j])
            i = j
        else:
            i += 1
    return np.array(drops)


def plot(res: dict) -> None:
    fig, ax = plt.subplots(figsize=(5, 3.6))
    vel, frc = res["velocity"], res["force"]
    ax.errorbar(
        [r["speed"] for r in vel],
        [r["drag_mean"] for r in vel],
        yerr=[r["drag_sem"] for r in vel],
        fmt="o-",
        label="velocity-driven: drag(V)",
    )
    ax.errorbar([r["speed_mean"] for r in frc], [r["force"] for r in frc],
                xerr=[r["speed_sem"] for r in frc], fmt="s", mfc="none",
                label="force-driven: F vs mean speed")  # fmt: skip
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("force (N)")
    ax.legend(frameon=False)
    fig.tight_layout()
    fig.savefig(HERE / "force_velocity.png", dpi=130)

    sp = res["spring"]
    t = np.array(sp["time"])
    f = np.array(sp["spring_force"])
    drops = force_drops(f, 2e-3)
    res["spring"]["drops"] = {"count": int(drops.size),
                              "median": float(np.median(drops)) if drops.size else math.nan,
                              "max": float(drops.max()) if drops.size else math.nan}  # fmt: skip
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    a1.plot(t, f, lw=0.8)
    a1.set_xlabel("time (s)")
    a1.set_ylabel("spring force (N)")
    a1.set_title(f"k = {sp['k']:g} N/m, V = {sp['speed'] * 100:g} cm/s")
    if drops.size:
        a2.hist(1000 * drops, bins=np.linspace(0.0, 1000 * drops.max() * 1.05, 9))
    a2.set_title(f"{drops.size} drops > 2 mN in {t[-1]:.2g} s")
    a2.set_xlabel("force drop (mN)")
    a2.set_ylabel("count")
    fig.tight_layout()
    fig.savefig(HERE / "spring_stick_slip.png", dpi=130)

    imp = res["impact"]
    fit = kd_fit(imp)
    res["kd_fit"] = fit
    v = np.array([r["impact_speed"] for r in imp])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    a1.plot(v, 100 * np.array([r["penetration"] for r in imp]), "o", label="DEM")
    vv = np.linspace(0.05, v.max() * 1.05, 100)
    a1.plot(
        vv,
        [100 * kd_depth(x, fit["d1"], fit["k_over_m"]) for x in vv],
        "-",
        label=f"Katsuragi-Durian: d1 = {100 * fit['d1']:.2g} cm, k = {fit['k']:.3g} N/m",
    )
    a1.set_xlabel("impact speed (m/s)")
    a1.set_ylabel("penetration (cm)")
    a1.legend(frameon=False, fontsize=8)
    a2.plot(v, 1000 * np.array([r["stop_time"] for r in imp]), "o")
    a2.set_xlabel("impact speed (m/s)")
    a2.set_ylabel("stopping time (ms)")
    fig.tight_layout()
    fig.savefig(HERE / "impact.png", dpi=130)

    rot = res["rotation"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 4.6), sharex=True)
    t = np.array(rot["time"])
    a1.plot(t, np.degrees(rot["angle"]))
    a1.set_ylabel("angle (deg)")
    a2.plot(t, 1000 * np.array(rot["torque"]), lw=0.8)
    a2.axhline(0.0, color="k", lw=0.5)
    a2.set_ylabel("torque (mN m)")
    a2.set_xlabel("time (s)")
    a1.set_title(f"ellipse dragged at {rot['speed']} m/s, rotation free (start 0.5 rad)")
    fig.tight_layout()
    fig.savefig(HERE / "free_rotation.png", dpi=130)


def main() -> None:
    if "--plot-only" in sys.argv:
        res = json.loads(RESULTS.read_text())
    elif "--spring-only" in sys.argv:  # redo the spring run alone, keep the rest
        res = json.loads(RESULTS.read_text())
        res["spring"] = spring_run()
        RESULTS.write_text(json.dumps(res, indent=1))
    else:
        res = compute()
        RESULTS.write_text(json.dumps(res, indent=1))  # before plotting: runs are costly
    plot(res)
    RESULTS.write_text(json.dumps(res, indent=1))
    print(json.dumps({k: res[k] for k in ("kd_fit", "cpu_wall_s")}, indent=1))
    print(json.dumps(res["spring"]["drops"]))


if __name__ == "__main__":
    main()
