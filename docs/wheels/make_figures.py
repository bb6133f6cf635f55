"""The single-wheel sweep of the wheels page (docs/wheels.md): runs, tables, RFT, figures.

Two wheels of rim radius R = 2.54 cm, smooth and with 8 grousers (4 mm high, 2 mm thick),
carrying 5 g (0.049 N per slab), driven at V = 5 cm/s along +x at six slips, three seeds
each, for three circumferences (47.9 cm) in a bed of 3200 of the paper's grains, 64 cm wide.

    python docs/wheels/make_figures.py --runs RUNS_DIR      # run what is missing, then all
    python docs/wheels/make_figures.py --no-run             # tables of RUNS_DIR's runs only
    python docs/wheels/make_figures.py --figures-only       # figures from the committed CSV

Each run is one ``graindrag run --json`` (``--threads 1 --resume``): its summary goes to
``RUNS_DIR/<name>.json`` only when the run has finished, so a killed sweep started again skips
the finished runs and redoes the one in flight (from its checkpoint, if it wrote one). Outputs:
``wheels-runs.csv`` (one row per run), ``wheels-means.csv`` (per wheel and slip: seed means,
standard errors of the seed means, RFT beside) and ``wheels-*.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RFT_TABLE = HERE.parent / "rft" / "rft-quick.nc"

DIAMETER = 0.0508  # m, rim diameter; R = 2.54 cm
RADIUS = DIAMETER / 2
SPEED = 0.05  # m/s, centre speed V
TRAVEL = 0.479  # m, three circumferences (3 x 2 pi R = 47.88 cm)
MASS = 0.005  # kg, the vertical load (0.049 N per slab)
GRAINS = 3200
WIDTH = 0.64  # m
SLIPS = (-0.2, 0.0, 0.2, 0.4, 0.6, 0.8)
SEEDS = (0, 1, 2)
GROUSERS = {
    "intruder.grousers": 8,
    "intruder.grouser_height": "4 mm",
    "intruder.grouser_thickness": "2 mm",
}
WHEELS: dict[str, dict[str, object]] = {"smooth": {}, "grousers": GROUSERS}
KEYS = (
    "slip",
    "sinkage_mean",
    "sinkage_sem",
    "drawbar_mean",
    "drawbar_sem",
    "torque_mean",
    "torque_sem",
    "cpu_s",
    "drag_cpu_s",
    "steps",
    "grains",
    "surface_height",
    "dt",
)


def run_name(wheel: str, slip: float, seed: int) -> str:
    """``<wheel>-s<slip x 100>-seed<seed>``: the file stem of one run."""
    return f"{wheel}-s{round(100 * slip):+04d}-seed{seed}"


def run_command(wheel: str, slip: float, seed: int, runs: Path) -> list[str]:
    """The ``graindrag run`` command line of one run of the sweep."""
    cmd = [
        "graindrag",
        "run",
        "--shape",
        "wheel",
        "--diameter",
        f"{100 * DIAMETER:g} cm",
        "--motion",
        "wheel",
        "--speed",
        f"{100 * SPEED:g} cm/s",
        "--depth",
        "5 mm",
        "--travel",
        f"{100 * TRAVEL:g} cm",
        "--grains",
        str(GRAINS),
        "--width",
        f"{100 * WIDTH:g} cm",
        "--seed",
        str(seed),
        "--threads",
        "1",
        "--set",
        f"drag.slip={slip}",
        "--set",
        f"drag.intruder_mass={MASS}",
        "--cache-dir",
        str(runs / "beds"),
        "--out",
        str(runs / f"{run_name(wheel, slip, seed)}.nc"),
        "--resume",
        "--quiet",
        "--json",
    ]
    for key, value in WHEELS[wheel].items():
        cmd += ["--set", f"{key}={value}"]
    return cmd


def cells() -> list[tuple[str, float, int]]:
    """Every run, seed by seed (a sweep cut short has whole seeds done first)."""
    return [(w, s, seed) for seed in SEEDS for w in WHEELS for s in SLIPS]


def sweep(runs: Path) -> None:
    """Run each run whose summary is missing; a finished one is skipped."""
    runs.mkdir(parents=True, exist_ok=True)
    for wheel, slip, seed in cells():
        out = runs / f"{run_name(wheel, slip, seed)}.json"
        if out.exists():
            continue
        t0 = time.time()
        proc = subprocess.run(
            run_command(wheel, slip, seed, runs),
            capture_output=True,
            text=True,
            env={**os.environ, "NUMBA_NUM_THREADS": "1"},
        )
        if proc.returncode != 0:
            sys.exit(f"{out.stem} failed:\n{proc.stderr[-3000:]}")
        summary = json.loads(proc.stdout.strip().splitlines()[-1])
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(summary))
        tmp.replace(out)
        print(
            f"{out.stem}: {time.time() - t0:.0f} s, sinkage {1e3 * summary['sinkage_mean']:.1f}"
            f" mm, drawbar {summary['drawbar_mean']:+.4f} N, torque "
            f"{summary['torque_mean']:+.2e} N m",
            flush=True,
        )


def collect(runs: Path) -> list[dict[str, object]]:
    """One row per finished run of the sweep (missing runs are left out)."""
    rows: list[dict[str, object]] = []
    for wheel, slip, seed in cells():
        path = runs / f"{run_name(wheel, slip, seed)}.json"
        if path.exists():
            summary = json.loads(path.read_text())
            row = {"wheel": wheel, "seed": seed, **{k: summary[k] for k in KEYS}}
            rows.append({**row, **track(path.with_suffix(".nc"), summary, wheel)})
    return rows


def track(result: Path, summary: dict[str, float], wheel: str) -> dict[str, float]:
    """From a run's result file: the largest sinkage of the whole run, the sinkage's trend
    over the averaging window (least squares, mm of sinkage per cm of travel), the pile the
    wheel pushes (the free surface's highest point ahead of the wheel's front, R or R + h
    ahead of the axle) and the rut behind
    it (the surface's mean at 2 to 3 R behind), both from the settled surface, averaged
    over the window in the wheel's frame (``cg_surface_height``)."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(result) as ds:
        surface = float(summary["surface_height"])
        sink = surface - (ds["y_intruder"].values - RADIUS)
        window = ds["in_average"].values.astype(bool)
        slope = np.polyfit(ds["x_intruder"].values[window], sink[window], 1)[0]
        x = ds["cg_x"].values
        h = ds["cg_surface_height"].values - surface
    behind = (x < -2 * RADIUS) & (x > -3 * RADIUS)
    front = float(_si(str(WHEELS[wheel].get("intruder.grouser_height", "0 m"))))
    return {
        "sinkage_max": float(sink.max()),
        "sinkage_trend": float(slope * 1e3 / 1e2),
        "pile": float(np.nanmax(h[x > RADIUS + front])),
        "rut": float(np.nanmean(h[behind])),
    }


def write_csv(path: Path, rows: list[dict[str, object]]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in row.items()})


def read_csv(path: Path) -> list[dict[str, object]]:
    """Rows of a CSV written by :func:`write_csv`, numbers as floats."""
    with path.open() as fh:
        return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _number(text: str) -> object:
    try:
        return float(text)
    except ValueError:
        return text


def seed_stats(values: list[float]) -> tuple[float, float]:
    """Mean over seeds and the standard error of that mean (NaN for one seed)."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, math.nan
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, math.sqrt(var / n)


def _si(text: str) -> float:
    """A length such as "4 mm" in metres."""
    from graindrag.units import to_si

    return float(to_si(text, "m"))


def omega_of(slip: float) -> float:
    """The wheel's angular speed (rad/s, CCW > 0): omega = -V / ((1 - s) R), clockwise."""
    return -SPEED / ((1.0 - slip) * RADIUS)


def rft_cli(wheel: str, sinkage: float, slip: float, angle: float) -> dict[str, float]:
    """``graindrag rft predict`` of the wheel at ``sinkage`` (rim's lowest point below the
    surface), moving at V along +x and turning at omega(slip), first grouser at ``angle``."""
    cmd = ["graindrag", "rft", "predict", "--shape", "wheel", "--rft", str(RFT_TABLE),
           "--set", f"intruder.diameter={DIAMETER}", "--sinkage", f"{sinkage} m",
           "--speed", f"{SPEED} m/s", "--omega", f"{omega_of(slip)} rad/s",
           "--angle", f"{angle} rad", "--json"]  # fmt: skip
    for key, value in WHEELS[wheel].items():
        cmd += ["--set", f"{key}={value}"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


#: Grouser phases RFT averages over (the DEM's time mean sees every phase): fractions of the
#: grouser spacing 2 pi / n.
PHASES = 4


def rft_at(wheel: str, sinkage: float, slip: float) -> dict[str, float]:
    """RFT drawbar (+x, = -drag), torque (CCW) and lift at the DEM's sinkage; a wheel with
    grousers is averaged over :data:`PHASES` grouser phases."""
    n = int(WHEELS[wheel].get("intruder.grousers", 0))  # type: ignore[call-overload]
    angles = [2 * math.pi / n * k / PHASES for k in range(PHASES)] if n else [0.0]
    res = [rft_cli(wheel, sinkage, slip, a) for a in angles]
    return {
        "rft_drawbar": -sum(r["drag"] for r in res) / len(res),
        "rft_torque": sum(r["torque"] for r in res) / len(res),
        "rft_lift": sum(r["lift"] for r in res) / len(res),
    }


def rft_sinkage(wheel: str, slip: float) -> float:
    """The sinkage at which RFT's lift carries the load m g (bisection, 0.01 mm): RFT's own
    sinkage, from the same table through the library call that ``rft predict`` makes."""
    import xarray as xr

    from graindrag.experiment import outline_from_config
    from graindrag.overrides import build_config
    from graindrag.rft import predict

    table = xr.load_dataset(RFT_TABLE)
    n = int(WHEELS[wheel].get("intruder.grousers", 0))  # type: ignore[call-overload]
    angles = [2 * math.pi / n * k / PHASES for k in range(PHASES)] if n else [0.0]
    outlines = []
    for angle in angles:
        flat = {"intruder.shape": "wheel", "intruder.diameter": DIAMETER,
                "intruder.angle_of_attack": angle, **WHEELS[wheel]}  # fmt: skip
        outlines.append(outline_from_config(build_config(flat)))

    def lift(sink: float) -> float:
        return sum(float(predict(o, sink - RADIUS, SPEED, table, omega=omega_of(slip))["lift"])
                   for o in outlines) / len(outlines)  # fmt: skip

    lo, hi, load = 1e-4, 2 * RADIUS, MASS * 9.81
    while hi - lo > 1e-5:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lift(mid) < load else (lo, mid)
    return 0.5 * (lo + hi)


def means(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    """Per wheel and slip: seed means and their standard errors, RFT beside."""
    out: list[dict[str, object]] = []
    for wheel in WHEELS:
        for slip in SLIPS:
            group = [r for r in rows if r["wheel"] == wheel and r["slip"] == slip]
            if not group:
                continue
            row: dict[str, object] = {"wheel": wheel, "slip": slip, "seeds": len(group)}
            for key in ("sinkage", "drawbar", "torque"):
                m, se = seed_stats([float(r[f"{key}_mean"]) for r in group])  # type: ignore[arg-type]
                row[key] = m
                row[f"{key}_se"] = se
            for key in ("sinkage_max", "sinkage_trend", "pile", "rut"):
                row[key], row[f"{key}_se"] = seed_stats([float(r[key]) for r in group])  # type: ignore[arg-type]
            row["sinkage_max"] = max(float(r["sinkage_max"]) for r in group)  # type: ignore[arg-type]
            del row["sinkage_max_se"]
            row.update(rft_at(wheel, float(row["sinkage"]), slip))  # type: ignore[arg-type]
            row["rft_sinkage"] = rft_sinkage(wheel, slip)
            row["cpu_s"] = sum(float(r["cpu_s"]) for r in group)  # type: ignore[arg-type]
            out.append(row)
    return out


def figures(table: list[dict[str, object]]) -> None:
    """wheels-forces.png (drawbar and torque against slip) and wheels-sinkage.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"smooth": ("C0", "o", "smooth"), "grousers": ("C3", "s", "8 grousers, 4 x 2 mm")}

    def series(wheel: str, key: str, scale: float) -> tuple[list[float], ...]:
        rows = [r for r in table if r["wheel"] == wheel]
        x = [float(r["slip"]) for r in rows]  # type: ignore[arg-type]
        y = [scale * float(r[key]) for r in rows]  # type: ignore[arg-type]
        e = [scale * float(r.get(f"{key}_se", 0.0)) for r in rows]  # type: ignore[arg-type]
        return x, y, e

    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8))
    panels = ((axes[0], "drawbar", 1e3, "drawbar pull $F_x$ (mN)"),
              (axes[1], "torque", 1e3, "grains' torque (mN m, CCW)"))  # fmt: skip
    for ax, key, scale, label in panels:
        for wheel, (color, marker, name) in style.items():
            x, y, e = series(wheel, key, scale)
            ax.errorbar(x, y, e, color=color, marker=marker, capsize=3, label=f"DEM, {name}")
            x, y, _ = series(wheel, f"rft_{key}", scale)
            ax.plot(x, y, color=color, ls="--", marker=marker, mfc="none", label=f"RFT, {name}")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("slip s")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "wheels-forces.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 3.6))
    for wheel, (color, marker, name) in style.items():
        x, y, e = series(wheel, "sinkage", 1e3)
        ax.errorbar(x, y, e, color=color, marker=marker, capsize=3, label=f"DEM, {name}")
        x, y, _ = series(wheel, "rft_sinkage", 1e3)
        ax.plot(x, y, color=color, ls="--", marker=marker, mfc="none",
                label=f"RFT lift = mg, {name}")  # fmt: skip
    ax.set_xlabel("slip s")
    ax.set_ylabel("sinkage (mm)")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "wheels-sinkage.png", dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("wheel-runs"), help="run directory")
    parser.add_argument("--no-run", action="store_true", help="tables of the finished runs")
    parser.add_argument("--figures-only", action="store_true", help="from the committed CSV")
    args = parser.parse_args()
    if args.figures_only:
        figures(read_csv(HERE / "wheels-means.csv"))
        return
    if not args.no_run:
        sweep(args.runs)
    rows = collect(args.runs)
    if not rows:
        sys.exit(f"no finished runs in {args.runs}")
    write_csv(HERE / "wheels-runs.csv", rows)
    table = means(rows)
    write_csv(HERE / "wheels-means.csv", table)
    figures(table)
    cpu = sum(float(r["cpu_s"]) for r in rows)  # type: ignore[arg-type]
    print(f"{len(rows)} runs, {cpu / 60:.1f} CPU min ({cpu / len(rows):.0f} s a run)")
    print(markdown(table))


def _pm(row: dict[str, object], key: str, scale: float, digits: int) -> str:
    m, se = scale * float(row[key]), scale * float(row[f"{key}_se"])  # type: ignore[arg-type]
    return f"{m:.{digits}f} ± {se:.{digits}f}"


def markdown(table: list[dict[str, object]]) -> str:
    """The page's table: per wheel and slip, DEM seed means ± SE and RFT beside."""
    lines = ["| wheel | s | sinkage (mm) | RFT sinkage (mm) | drawbar (mN) | RFT drawbar (mN) "
             "| torque (mN m) | RFT torque (mN m) | RFT lift (mN) | pile (mm) |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in table:
        lines.append(
            f"| {r['wheel']} | {float(r['slip']):+.1f} | {_pm(r, 'sinkage', 1e3, 1)} "  # type: ignore[arg-type]
            f"| {1e3 * float(r['rft_sinkage']):.1f} | {_pm(r, 'drawbar', 1e3, 1)} "  # type: ignore[arg-type]
            f"| {1e3 * float(r['rft_drawbar']):.1f} | {_pm(r, 'torque', 1e3, 3)} "  # type: ignore[arg-type]
            f"| {1e3 * float(r['rft_torque']):.3f} | {1e3 * float(r['rft_lift']):.0f} "  # type: ignore[arg-type]
            f"| {_pm(r, 'pile', 1e3, 1)} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
