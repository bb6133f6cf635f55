"""The frozen far field against the live one on the paper's beds (a validation script).

For every shape, V = 10.3, 103 and 309 cm/s and D = 3.75 and 15 cm on the paper's speed bed
(31,276 grains, 100 cm box), and the circle at D = 37.5 cm on its depth bed (46,900 grains),
each seed runs once with ``numerics.far_field = "live"`` and once ``"frozen"`` from the same
settled bed. It reports, per case, the seed-averaged difference frozen - live of drag, lift,
top/bottom lift and contacts in units of the combined standard error and in percent, the
moving fraction and the speedup (CPU time live / frozen of the drag phase and end to end).

Every finished run is appended to ``--out``/runs.jsonl at once (resume by starting again).
Travel is ``--travel`` (default the paper's 81 cm); ``--slow-travel`` shortens the 10.3 cm/s
runs, which cost ten times the others per centimetre.

    python benchmarks/far_field.py [--seeds 2] [--travel 0.81] [--slow-travel 0.2] [--json]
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

from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment

SHAPES = ("circle", "half_circle", "inverted_half_circle")
SPEEDS = (0.103, 1.03, 3.09)
DEPTHS = (0.0375, 0.15)
DEEP = ("circle", 1.03, 0.375, 46900)
MEASURES = ("drag", "lift", "lift_top", "lift_bottom", "contacts")


def cases(deep: bool) -> list[tuple[str, float, float, int]]:
    out = [(s, v, d, 31276) for s in SHAPES for v in SPEEDS for d in DEPTHS]
    return out + ([DEEP] if deep else [])


def run_config(shape, speed, depth, grains, seed, far_field, travel, extra) -> RunConfig:
    return RunConfig.model_validate(
        {
            "intruder": {"shape": shape},
            "container": {"width": 1.0},
            "bed": {"grains": grains, "seed": seed},
            "drag": {"speed": speed, "depth": depth, "travel": travel},
            "measure": {"snapshots": 2},
            "numerics": {"threads": 1, "far_field": far_field, **extra},
        }
    )


def key(shape, speed, depth, grains, seed, far_field) -> str:
    return f"{shape}/{speed:g}/{depth:g}/{grains}/{seed}/{far_field}"


def compare(done: dict[str, dict], seeds: list[int], deep: bool) -> list[dict[str, Any]]:
    """Frozen - live per case: differences in combined standard errors and percent."""
    table = []
    for shape, speed, depth, grains in cases(deep):
        pairs = [
            (done.get(key(shape, speed, depth, grains, s, "live")),
             done.get(key(shape, speed, depth, grains, s, "frozen")))
            for s in seeds
        ]  # fmt: skip
        pairs = [(a, b) for a, b in pairs if a is not None and b is not None]
        if not pairs:
            continue
        row: dict[str, Any] = {"shape": shape, "speed": speed, "depth": depth,
                               "grains": grains, "seeds": len(pairs)}  # fmt: skip
        ok = True
        for name in MEASURES:
            live = np.array([a[f"{name}_mean"] for a, _ in pairs])
            frozen = np.array([b[f"{name}_mean"] for _, b in pairs])
            se_l = math.sqrt(sum(a[f"{name}_sem"] ** 2 for a, _ in pairs)) / len(pairs)
            se_f = math.sqrt(sum(b[f"{name}_sem"] ** 2 for _, b in pairs)) / len(pairs)
            diff = float(frozen.mean() - live.mean())
            comb = math.hypot(se_l, se_f)
            row[f"{name}_live"] = float(live.mean())
            row[f"{name}_frozen"] = float(frozen.mean())
            row[f"{name}_diff_se"] = diff / comb if comb > 0 else math.inf
            scale = abs(live.mean()) if name in ("drag", "contacts") else abs(
                row["drag_live"]
            )  # fmt: skip
            row[f"{name}_diff_pct"] = 100 * diff / scale if scale > 0 else math.inf
            ok = ok and abs(row[f"{name}_diff_se"]) <= 2.0
        ok = ok and abs(row["drag_diff_pct"]) <= 5.0
        row["agrees"] = bool(ok)
        row["moving_fraction"] = float(np.mean([b["moving_fraction_mean"] for _, b in pairs]))
        cpu_l = sum(a["cpu_s"] for a, _ in pairs)
        cpu_f = sum(b["cpu_s"] for _, b in pairs)
        drag_l = sum(a["drag_wall_s"] for a, _ in pairs)
        drag_f = sum(b["drag_wall_s"] for _, b in pairs)
        row.update(cpu_live_s=cpu_l, cpu_frozen_s=cpu_f, speedup_cpu=cpu_l / cpu_f,
                   speedup_drag_phase=drag_l / drag_f)  # fmt: skip
        table.append(row)
    return table


def picture(run_file: str, path: str) -> None:
    """The last snapshot of a frozen-far-field run, frozen grains (velocity and spin exactly
    zero) grey, moving grains coloured by log10 speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import xarray as xr
    from matplotlib.collections import EllipseCollection

    ds = xr.open_dataset(run_file)
    k = ds.sizes["snapshot"] - 1
    x, y = ds["grain_x"].values[k], ds["grain_y"].values[k]
    vx, vy, w = (ds[v].values[k] for v in ("grain_vx", "grain_vy", "grain_spin"))
    d = 2 * ds["grain_radius"].values
    frozen = (vx == 0) & (vy == 0) & (w == 0)
    speed = np.log10(np.maximum(np.hypot(vx, vy), 1e-5))
    fig, ax = plt.subplots(figsize=(12, 4.2))
    for mask, kw in ((frozen, {"facecolors": "0.75"}), (~frozen, {})):
        coll = EllipseCollection(d[mask], d[mask], 0.0, units="x", offsets=np.column_stack(
            [x[mask], y[mask]]), offset_transform=ax.transData, **kw)  # fmt: skip
        if not kw:
            coll.set_array(speed[mask])
            coll.set_cmap("viridis")
            coll.set_clim(-3, 0)
            fig.colorbar(coll, ax=ax, label="log10 speed (m/s), moving grains", shrink=0.8)
        ax.add_collection(coll)
    ix = float(ds["snapshot_intruder_x"].values[k])
    iy = float(ds["snapshot_intruder_y"].values[k])
    ax.plot(ix + ds["intruder_outline_x"].values, iy + ds["intruder_outline_y"].values, "r-")
    ax.set_xlim(0, float(x.max()) + 0.005)
    ax.set_ylim(0, float(y.max()) + 0.005)
    ax.set_aspect("equal")
    ax.set_title(f"frozen far field: {frozen.mean():.0%} of the grains frozen (grey) at "
                 f"t = {float(ds['snapshot_time'].values[k]):.3f} s")  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--travel", type=float, default=0.81)
    ap.add_argument("--slow-travel", type=float, default=None, help="travel at 10.3 cm/s (m)")
    ap.add_argument("--no-deep", action="store_true", help="skip the 46,900-grain bed")
    ap.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated subset")
    ap.add_argument("--set", action="append", default=[], help="numerics.NAME=VALUE")
    ap.add_argument("--out", default="far-field-validation")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--picture", nargs=2, metavar=("RUN.nc", "OUT.png"),
                    help="only draw a frozen run's last snapshot, frozen/moving")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.picture:
        picture(*args.picture)
        return 0
    extra = {}
    for item in args.set:
        name, value = item.split("=", 1)
        extra[name.removeprefix("numerics.")] = value
    seeds = list(range(1, args.seeds + 1))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "runs.jsonl"
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            row = json.loads(line)
            done[row["key"]] = row
    t0 = time.perf_counter()
    if not args.report_only:
        for seed in seeds:
            for shape, speed, depth, grains in cases(not args.no_deep):
                if shape not in args.shapes.split(","):
                    continue
                travel = args.travel
                if speed < 0.2 and args.slow_travel is not None:
                    travel = args.slow_travel
                for far_field in ("live", "frozen"):
                    k = key(shape, speed, depth, grains, seed, far_field)
                    if k in done:
                        continue
                    cfg = run_config(shape, speed, depth, grains, seed, far_field, travel, extra)
                    nc = out / f"{k.replace('/', '_')}.nc"
                    summary = DragExperiment(cfg).run(out=nc).summary
                    row = {"key": k, "travel": travel, **summary}
                    with log.open("a") as fh:
                        fh.write(json.dumps(row) + "\n")
                    done[k] = row
                    print(f"{k}: drag {summary['drag_mean']:.4g} N, moving "
                          f"{summary['moving_fraction_mean']:.2f}, cpu {summary['cpu_s']:.0f} s",
                          file=sys.stderr, flush=True)  # fmt: skip
    table = compare(done, seeds, not args.no_deep)
    result = {"table": table, "all_agree": all(r["agrees"] for r in table),
              "wall_s": time.perf_counter() - t0}  # fmt: skip
    (out / "result.json").write_text(json.dumps(result, indent=1))
    if args.json:
        print(json.dumps({k: result[k] for k in ("all_agree",)} | {"cases": len(table)}))
    else:
        for r in table:
            cells = " ".join(f"{n}={r[f'{n}_diff_se']:+.1f}se/{r[f'{n}_diff_pct']:+.1f}%"
                             for n in MEASURES)  # fmt: skip
            print(f"{r['shape']:20s} V={r['speed']:<5g} D={r['depth']:<6g} "
                  f"{'ok ' if r['agrees'] else 'BAD'} moving={r['moving_fraction']:.2f} "
                  f"x{r['speedup_cpu']:.2f} {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
