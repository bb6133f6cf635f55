"""What a larger time step does to the measured forces: a dt-convergence study (a script).

Drags the circle and the half circle at V = 10.3, 61.8 and 309 cm/s and D = 3.75 and 15 cm on
reduced beds, each seed's bed settled once (at ``--bed-fraction``, so only the drag-phase step
varies), with ``numerics.dt_fraction`` = 10, 15, 20, 25, 35, 50, 100. For every case and
measurement (drag, lift, top/bottom lift, contacts) it reports the seed-averaged difference
from dt_fraction = 100 in units of the combined standard error and in percent, and the
largest step (smallest fraction) at which every case agrees with dt_fraction = 100 within
2 combined standard errors and 3% (the percent rule applies to drag and contacts; the lifts
change sign across cases, so their 3% is taken of the case's drag, the force scale).

A second part settles each seed's bed at ``--settle-fractions`` and compares the free
surface, the packing fraction below it and the drag of one case (circle, 61.8 cm/s, 3.75 cm,
at dt_fraction 50) with the bed settled at t_c/50.

Every finished run is appended to ``--out``/runs.jsonl at once; started again, the script
skips what is there (a killed study loses at most the run in progress).

    python benchmarks/dt_convergence.py --scale quick [--seeds 3] [--json] [--out DIR]

``--scale quick``: a 15 cm box of 4,691 grains (the paper's 31,276 per metre, so the bed
keeps its ~30 cm height), 6 cm of travel (ending 4 cm from the wall) of which the last 3 cm
are averaged, samples every 0.5 mm. ``--scale full``: the paper's 100 cm box, 31,276
grains, 81 cm of travel.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from graindrag.bed import settled_bed
from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment
from graindrag.simulation import SimulationBlowup

SHAPES = ("circle", "half_circle")
SPEEDS = (0.103, 0.618, 3.09)
DEPTHS = (0.0375, 0.15)
FRACTIONS = (10, 15, 20, 25, 35, 50, 100)
MEASURES = ("drag", "lift", "lift_top", "lift_bottom", "contacts")
SCALES = {
    "quick": {"width": 0.15, "grains": 4691, "travel": 0.06, "sample": 5e-4},
    "full": {"width": 1.0, "grains": 31276, "travel": 0.81, "sample": 1e-3},
}
REFERENCE = 100
SETTLE_CASE = ("circle", 0.618, 0.0375)


def run_config(
    scale: dict, shape: str, speed: float, depth: float, seed: int, fraction: float,
    bed_fraction: float,
) -> RunConfig:  # fmt: skip
    """One run of the study: drag at ``fraction``, bed settled at ``bed_fraction``."""
    return RunConfig.model_validate(
        {
            "intruder": {"shape": shape},
            "container": {"width": scale["width"]},
            "bed": {"grains": scale["grains"], "seed": seed, "settle_dt_fraction": bed_fraction},
            "drag": {"speed": speed, "depth": depth, "travel": scale["travel"]},
            "measure": {"sample_interval": scale["sample"] / speed, "snapshots": 0},
            "numerics": {"dt_fraction": fraction, "threads": 1},
        }
    )


def packing_fraction(state, width: float, surface: float, margin: float = 0.01) -> float:
    """Disk area over box area in the interior (``margin`` from the walls, floor and surface)."""
    x, y, r = state.dyn[0], state.dyn[1], state.radius
    inside = (x > margin) & (x < width - margin) & (y > margin) & (y < surface - margin)
    area = (width - 2 * margin) * (surface - 2 * margin)
    return float(np.sum(np.pi * r[inside] ** 2) / area)


def load_done(path: Path) -> dict[str, dict]:
    done: dict[str, dict] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                done[row["key"]] = row
    return done


def append(path: Path, row: dict) -> None:
    with path.open("a") as fh:
        fh.write(json.dumps(row) + "\n")
        fh.flush()


def seed_average(rows: list[dict], name: str) -> tuple[float, float]:
    """Mean over seeds and its standard error from the runs' block-average errors."""
    means = np.array([r[f"{name}_mean"] for r in rows])
    sems = np.array([r[f"{name}_sem"] for r in rows])
    return float(means.mean()), float(math.sqrt(np.sum(sems**2)) / len(rows))


def compare(done: dict[str, dict], seeds: list[int], fractions: list[int]) -> dict[str, Any]:
    """Differences from dt_fraction = 100 per case, measure and fraction; the chosen default."""
    table = []
    passing = {f: True for f in fractions}
    for shape in SHAPES:
        for speed in SPEEDS:
            for depth in DEPTHS:
                ref_rows = [done.get(_key(shape, speed, depth, s, REFERENCE)) for s in seeds]
                if any(r is None for r in ref_rows):
                    continue
                drag_ref, _ = seed_average(ref_rows, "drag")
                for f in fractions:
                    rows = [done.get(_key(shape, speed, depth, s, f)) for s in seeds]
                    if any(r is None for r in rows):
                        passing[f] = False
                        continue
                    if any("blowup" in r for r in rows):
                        passing[f] = False
                        table.append({"shape": shape, "speed": speed, "depth": depth,
                                      "fraction": f, "agrees": False, "blowup": True})
                        continue
                    entry: dict[str, Any] = {
                        "shape": shape, "speed": speed, "depth": depth, "fraction": f,
                        "dt": rows[0]["dt"], "cpu_s": float(sum(r["cpu_s"] for r in rows)),
                    }  # fmt: skip
                    ok = True
                    for name in MEASURES:
                        mean, sem = seed_average(rows, name)
                        ref, ref_sem = seed_average(ref_rows, name)
                        comb = math.hypot(sem, ref_sem)
                        diff = mean - ref
                        scale = abs(ref) if name in ("drag", "contacts") else abs(drag_ref)
                        in_se = diff / comb if comb > 0 else math.inf
                        pct = 100.0 * diff / scale if scale > 0 else math.inf
                        entry[name] = mean
                        entry[f"{name}_sem"] = sem
                        entry[f"{name}_diff_se"] = in_se
                        entry[f"{name}_diff_pct"] = pct
                        ok = ok and abs(in_se) <= 2.0 and abs(pct) <= 3.0
                    entry["agrees"] = ok
                    passing[f] = passing[f] and ok
                    table.append(entry)
    # the largest step such that it and every smaller step agree
    chosen = None
    for f in sorted(fractions):
        if all(passing[g] for g in fractions if g >= f):
            chosen = f
            break
    return {"table": table, "passing": passing, "chosen_fraction": chosen}


def trend(done: dict[str, dict], seeds: list[int], fractions: list[int]) -> dict[str, Any]:
    """The systematic effect of the step, pooled over the fractions of each case.

    Velocity Verlet's error grows as dt^2, so each case's seed-averaged measurement is fitted
    (weighted least squares, weights 1/SE^2) as ``q(f) = q_inf + c (100 / f)^2``; the fitted
    shift from f = 100 at fraction f is ``c ((100/f)^2 - 1)`` with its standard error. One
    pair of runs cannot resolve a few percent (their block errors are 3-15% here); the fit
    over seven fractions can. Per fraction: the largest fitted shift over cases and
    measures, in percent of the case's scale (drag for forces, contacts for contacts), with
    its error; and how many raw differences exceed 2 combined standard errors (about 5% of
    them would by chance if the errors are right).
    """
    per_fraction: dict[int, dict[str, Any]] = {
        f: {"max_shift_pct": 0.0, "max_shift_err_pct": 0.0, "worst": None} for f in fractions
    }
    cases = []
    for shape in SHAPES:
        for speed in SPEEDS:
            for depth in DEPTHS:
                rows_f = {}
                for f in fractions:
                    rows = [done.get(_key(shape, speed, depth, s, f)) for s in seeds]
                    if all(r is not None and "blowup" not in r for r in rows):
                        rows_f[f] = rows
                if len(rows_f) < 3 or REFERENCE not in rows_f:
                    continue
                drag_ref, _ = seed_average(rows_f[REFERENCE], "drag")
                case = {"shape": shape, "speed": speed, "depth": depth, "fits": {}}
                for name in MEASURES:
                    fs = np.array(sorted(rows_f), dtype=float)
                    avg = [seed_average(rows_f[int(f)], name) for f in fs]
                    q = np.array([a for a, _ in avg])
                    se = np.array([max(b, 1e-12) for _, b in avg])
                    x = (100.0 / fs) ** 2
                    design = np.column_stack([np.ones_like(x), x]) / se[:, None]
                    coef, *_ = np.linalg.lstsq(design, q / se, rcond=None)
                    cov = np.linalg.inv(design.T @ design)
                    ref, _ = seed_average(rows_f[REFERENCE], name)
                    scale = abs(ref) if name == "contacts" else abs(drag_ref)
                    case["fits"][name] = {"q_inf": coef[0], "c": coef[1],
                                          "c_err": math.sqrt(cov[1, 1])}  # fmt: skip
                    for f in fractions:
                        lever = (100.0 / f) ** 2 - 1.0
                        shift = 100 * coef[1] * lever / scale
                        err = 100 * math.sqrt(cov[1, 1]) * lever / scale
                        pf = per_fraction[f]
                        if abs(shift) > abs(pf["max_shift_pct"]):
                            pf.update(max_shift_pct=shift, max_shift_err_pct=err,
                                      worst=f"{shape} V={speed:g} D={depth:g} {name}")
                cases.append(case)
    for f in fractions:
        entries = [
            e for e in compare(done, seeds, [f])["table"] if not e.get("blowup")
        ]
        out = sum(abs(e[f"{n}_diff_se"]) > 2 for e in entries for n in MEASURES)
        per_fraction[f]["raw_beyond_2se"] = int(out)
        per_fraction[f]["raw_compared"] = len(entries) * len(MEASURES)
    chosen = None
    for f in sorted(fractions):
        ok = all(
            abs(per_fraction[g]["max_shift_pct"]) <= 3.0
            or abs(per_fraction[g]["max_shift_pct"]) <= 2 * per_fraction[g]["max_shift_err_pct"]
            for g in fractions
            if g >= f
        )
        if ok:
            chosen = f
            break
    return {"per_fraction": per_fraction, "cases": cases, "chosen_fraction_trend": chosen}


def figure(result: dict[str, Any], path: str) -> None:
    """Per measurement: every case's seed-averaged difference from dt_fraction = 100 (percent
    of its scale, with its combined error) against (100/f)^2, the fitted dt^2 trends and the
    3% band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(MEASURES), figsize=(3.2 * len(MEASURES), 3.2), sharex=True)
    table = [e for e in result["table"] if not e.get("blowup")]
    fits = {(c["shape"], c["speed"], c["depth"]): c["fits"] for c in result["trend"]["cases"]}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    lever = np.linspace(0, 100, 50)
    for ax, name in zip(axes, MEASURES, strict=True):
        for k, case in enumerate(sorted({(e["shape"], e["speed"], e["depth"]) for e in table})):
            rows = sorted((e for e in table if (e["shape"], e["speed"], e["depth"]) == case),
                          key=lambda e: e["fraction"])  # fmt: skip
            x = np.array([(100 / e["fraction"]) ** 2 for e in rows])
            y = np.array([e[f"{name}_diff_pct"] for e in rows])
            ref = next(e for e in rows if e["fraction"] == REFERENCE)
            scale = abs(ref[name]) if name == "contacts" else abs(ref["drag"])
            c = colors[k % len(colors)]
            ax.plot(x, y, "o", ms=3, color=c, alpha=0.6)
            fit = fits.get(case, {}).get(name)
            if fit is not None and scale > 0:
                ax.plot(lever, 100 * fit["c"] * (lever - 1) / scale, "-", color=c, lw=0.8)
        ax.axhspan(-3, 3, color="0.9", zorder=0)
        ax.axvline((100 / 25) ** 2, color="k", lw=0.6, ls=":")
        ax.set_title(name)
        ax.set_xlabel("(100 / dt_fraction)^2")
        ax.set_ylim(-40, 40)
    axes[0].set_ylabel("difference from t_c/100 (% of scale)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _key(shape: str, speed: float, depth: float, seed: int, fraction: float) -> str:
    return f"drag/{shape}/{speed:g}/{depth:g}/{seed}/{fraction:g}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", choices=sorted(SCALES), default="quick")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--fractions", default=",".join(str(f) for f in FRACTIONS))
    ap.add_argument("--bed-fraction", type=float, default=50.0)
    ap.add_argument("--settle-fractions", default="15,20,25,35,50")
    ap.add_argument("--out", default="dt-convergence", help="folder for runs.jsonl (resume)")
    ap.add_argument("--report-only", action="store_true", help="tabulate what is done")
    ap.add_argument("--figure", default=None, help="write the convergence figure (PNG) here")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    scale = SCALES[args.scale]
    seeds = list(range(1, args.seeds + 1))
    fractions = [int(f) for f in args.fractions.split(",")]
    if REFERENCE not in fractions:
        fractions.append(REFERENCE)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "runs.jsonl"
    done = load_done(log)
    t0 = time.perf_counter()
    if not args.report_only:
        for seed in seeds:
            for f in sorted(fractions, reverse=True):
                for shape in SHAPES:
                    for speed in SPEEDS:
                        for depth in DEPTHS:
                            key = _key(shape, speed, depth, seed, f)
                            if key in done:
                                continue
                            cfg = run_config(scale, shape, speed, depth, seed, f, args.bed_fraction)
                            try:
                                summary = DragExperiment(cfg).run().summary
                            except SimulationBlowup as exc:
                                summary = {"blowup": str(exc), "cpu_s": math.nan,
                                           "drag_mean": math.nan}  # fmt: skip
                            row = {"key": key, **summary}
                            append(log, row)
                            done[key] = row
                            print(f"{key}: drag {summary['drag_mean']:.4g} N, cpu "
                                  f"{summary['cpu_s']:.0f} s", file=sys.stderr, flush=True)
        for seed in seeds:
            for sf in [float(x) for x in args.settle_fractions.split(",")]:
                key = f"settle/{seed}/{sf:g}"
                if key in done:
                    continue
                shape, speed, depth = SETTLE_CASE
                cfg = run_config(scale, shape, speed, depth, seed, 50, sf)
                bed = settled_bed(cfg)
                summary = DragExperiment(cfg).run().summary
                row = {
                    "key": key, "seed": seed, "settle_fraction": sf,
                    "surface": bed.surface_height, "settle_time": bed.settle_time,
                    "packing": packing_fraction(bed.state, scale["width"], bed.surface_height),
                    "drag_mean": summary["drag_mean"], "drag_sem": summary["drag_sem"],
                }  # fmt: skip
                append(log, row)
                done[key] = row
    result = compare(done, seeds, fractions)
    result["trend"] = trend(done, seeds, fractions)
    settle_rows = [r for r in done.values() if r["key"].startswith("settle/")]
    result["settling"] = settle_rows
    result.update(scale=args.scale, seeds=seeds, wall_s=time.perf_counter() - t0)
    (out / "result.json").write_text(json.dumps(result, indent=1))
    if args.figure:
        figure(result, args.figure)
    if args.json:
        keys = ("chosen_fraction", "passing", "scale")
        print(json.dumps({k: result[k] for k in keys}
                         | {"chosen_fraction_trend": result["trend"]["chosen_fraction_trend"]}))
    else:
        for e in result["table"]:
            if e.get("blowup"):
                print(f"{e['shape']:12s} V={e['speed']:<6g} D={e['depth']:<6g} "
                      f"f={e['fraction']:<4d} BLOW-UP")
                continue
            cells = " ".join(
                f"{n}={e[f'{n}_diff_se']:+.1f}se/{e[f'{n}_diff_pct']:+.1f}%" for n in MEASURES
            )
            print(f"{e['shape']:12s} V={e['speed']:<6g} D={e['depth']:<6g} f={e['fraction']:<4d}"
                  f" {'ok ' if e['agrees'] else 'BAD'} {cells}")
        print(f"chosen dt_fraction (pairwise rule): {result['chosen_fraction']}")
        for f, pf in sorted(result["trend"]["per_fraction"].items()):
            print(f"f={f:<4d} largest fitted shift {pf['max_shift_pct']:+.1f} +- "
                  f"{pf['max_shift_err_pct']:.1f}% ({pf['worst']}); raw beyond 2 SE: "
                  f"{pf.get('raw_beyond_2se')}/{pf.get('raw_compared')}")
        print(f"chosen dt_fraction (trend rule): {result['trend']['chosen_fraction_trend']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
