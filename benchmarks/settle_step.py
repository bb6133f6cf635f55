"""Does the settling step converge? Packing and drag against ``bed.settle_dt_fraction``
(issue "Beyond the paper's grains": settling converged in the step). A script, not a test.

The reduced case of that issue: 3,000 of the paper's grains in a 30 cm box, a circle 3.75 cm
deep dragged 20 cm at each speed, beds settled at t_c/F for each F and each tangential law,
the drag at the default step. For every (law, F, seed) it records the bed's surface height
and packing fraction (the grains' area over width x surface) and the drag and lift means of
each speed. Runs go to ``--runs`` (a finished run is read back, not redone: a killed script
continues); the per-(law, F) means over seeds, with standard errors, print as one JSON line
with ``--json``.

    python benchmarks/settle_step.py --runs DIR [--laws coulomb spring]
        [--fractions 25 50 100 200] [--seeds 1 2 ... 10] [--speeds 1.03 2.47] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

import graindrag
from graindrag.experiment import config_from_overrides

BASE = {"grains": 3000, "width": 0.30, "travel": 0.20, "depth": 0.0375, "threads": 1,
        "measure.cg": False}  # fmt: skip


def run_one(runs: Path, law: str, fraction: float, seed: int, speed: float) -> dict:
    cfg = config_from_overrides(
        **BASE, seed=seed, speed=speed,
        **{"bed.settle_dt_fraction": fraction, "contact.tangential": law},
    )  # fmt: skip
    out = runs / f"{law}-F{fraction:g}-s{seed}-V{speed:g}.nc"
    res = graindrag.run(cfg, out=out, cache=runs / "beds", resume=True)
    s = res.summary
    area = float(np.sum(math.pi * res.dataset["grain_radius"].values ** 2))
    return {
        "law": law, "fraction": fraction, "seed": seed, "speed": speed,
        "surface": float(s["surface_height"]),
        "packing": area / (BASE["width"] * float(s["surface_height"])),
        "drag": float(s["drag_mean"]), "drag_sem": float(s["drag_sem"]),
        "lift": float(s["lift_mean"]), "cpu_s": float(s.get("cpu_s", math.nan)),
    }  # fmt: skip


def pooled(rows: list[dict]) -> dict:
    """Means over seeds with the seeds' standard error, per (law, F, speed)."""
    out = {}
    for key in sorted({(r["law"], r["fraction"], r["speed"]) for r in rows}):
        sel = [r for r in rows if (r["law"], r["fraction"], r["speed"]) == key]
        cell = {"seeds": len(sel)}
        for name in ("surface", "packing", "drag", "lift"):
            v = np.array([r[name] for r in sel])
            sem = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
            cell[name] = [float(v.mean()), sem]
        out[f"{key[0]} F={key[1]:g} V={key[2]:g}"] = cell
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--laws", nargs="+", default=["coulomb", "spring"])
    ap.add_argument("--fractions", type=float, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.03, 2.47])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.runs.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:  # seed-major: a stopped script has every F for its first seeds
        for law in args.laws:
            for fraction in args.fractions:
                for speed in args.speeds:
                    rows.append(run_one(args.runs, law, fraction, seed, speed))
                    if not args.json:
                        print(json.dumps(rows[-1]), flush=True)
    result = {"cells": pooled(rows), "runs": rows}
    print(json.dumps(result) if args.json else json.dumps(result["cells"], indent=1))


if __name__ == "__main__":
    main()
