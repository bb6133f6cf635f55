"""Verlet skin against drag-phase throughput at full scale (a script, not a test).

From one relaxed state of the paper's speed bed (31,276 grains, circle 7.5 cm deep), times
``--steps`` drag steps on 1 thread at each skin in turn, ``--rounds`` times, and prints the
particle-steps per CPU second and the list rebuilds per 100 steps. The skin does not change
the physics (the list is rebuilt before any grain could have moved half of it), only the
balance between rebuilds and listed pairs.

    python benchmarks/skin_scan.py [--speed 1.03] [--skins 3e-4,4.5e-4,6e-4,9e-4] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from graindrag.config import RunConfig
from graindrag.experiment import DragExperiment
from graindrag.kernels import engine


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=1.03, help="intruder speed (m/s)")
    ap.add_argument("--skins", default="3e-4,4.5e-4,6e-4,9e-4", help="skins (m), comma-separated")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    skins = [float(s) for s in args.skins.split(",")]
    cfg = RunConfig.model_validate(
        {
            "bed": {"grains": 31276, "seed": 0},
            "drag": {"speed": args.speed, "depth": 0.075, "travel": 0.6},
            "numerics": {"threads": 1},
        }
    )
    sim0, _, _ = DragExperiment(cfg).prepare()
    rates: dict[float, list[float]] = {s: [] for s in skins}
    rebuilds: dict[float, float] = {}
    for _ in range(max(1, args.rounds)):  # skins in turn: a slow spell hits them alike
        for skin in skins:
            sim = sim0.copy(threads=1, intruder_velocity=(args.speed, 0.0))
            sim.par[engine.PAR_SKIN] = skin
            sim.invalidate()
            sim.run(300)  # compiles (first time) and builds the lists with this skin
            r0 = sim.rebuilds
            t0 = time.process_time()
            sim.run(args.steps)
            rates[skin].append(sim.state.n * args.steps / (time.process_time() - t0))
            rebuilds[skin] = 100.0 * (sim.rebuilds - r0) / args.steps
    table = [
        {
            "skin": s,
            "particle_steps_per_cpu_s": float(np.median(rates[s])),
            "all": rates[s],
            "rebuilds_per_100_steps": rebuilds[s],
        }
        for s in skins
    ]
    if args.json:
        print(json.dumps({"speed": args.speed, "dt": sim0.dt, "table": table}))
    else:
        for row in table:
            print(
                f"skin {row['skin'] * 1e3:.2f} mm: {row['particle_steps_per_cpu_s']:.3e} "
                f"particle-steps/CPU s, {row['rebuilds_per_100_steps']:.1f} rebuilds/100 steps"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
