"""Particle-steps/s of the batched CUDA engine vs the CPU engine on 1 thread (a script).

Beds: a triangular lattice of the paper's bidisperse disks (random species, pitch 0.998 of
the large diameter, so large-large neighbours touch by ~7 um) in the paper's 100 cm box,
31,276 grains (~32 cm deep), with the paper's 2.54 cm circle carved in 3.75 cm below the top
and dragged at 1.03 m/s; dt = t_c/50 at 2.06 m/s as in a run. A lattice, not a settled bed:
it is built in no time on a machine without the bed cache (settling one takes hours on one
core); ``contacts_per_grain`` and ``neighbors_per_grain`` say how it compares (the settled
paper bed: 4.35 contacts per grain, docs/performance.md). Each system of a batch has its own
seed.

Measures: one system on the GPU, batches of ``--batches`` systems, and one system on the CPU
engine with 1 thread, all on this machine; and the largest force difference GPU vs CPU on the
first state, relative to the largest force (goal 1e-12). ``--json`` prints one line.

    python benchmarks/gpu_throughput.py [--grains 31276] [--batches 1,8,32,80] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np

from graindrag import intruder as shapes
from graindrag.config import Contact, Grains, Numerics
from graindrag.kernels.diagnostics import contact_counts
from graindrag.simulation import Simulation, auto_dt
from graindrag.state import GrainState


def lattice_sim(n: int, width: float, seed: int, backend: str) -> Simulation:
    """The benchmark bed (see the module docstring) as a Simulation on ``backend``."""
    g = Grains()
    rng = np.random.default_rng(seed)
    d_l = max(g.diameters)
    pitch = 0.998 * d_l
    per_row = int((width - d_l) / pitch)
    rows = math.ceil(n / per_row)
    k = np.arange(rows * per_row)[:n]
    row, col = k // per_row, k % per_row
    x = 0.5 * d_l + col * pitch + 0.5 * pitch * (row % 2)
    y = 0.5 * d_l + row * pitch * math.sqrt(3.0) / 2.0
    small = rng.random(n) < g.fraction_small
    r = np.where(small, 0.5 * min(g.diameters), 0.5 * d_l)
    m = np.where(small, g.masses[0], g.masses[1])
    body = shapes.circle(0.0254)
    top = float(y.max())
    centre = (min(0.1, 0.3 * width), max(top - 0.0375, 0.5 * top))  # small beds: smoke tests
    keep = body.closest_points(np.column_stack([x - centre[0], y - centre[1]]))[2] > r
    state = GrainState.from_arrays(x[keep], y[keep], r[keep], m[keep])
    speed = 1.03
    dt = auto_dt(float(m.min()), Contact().kappa, 2.0 * speed, 50.0)
    return Simulation(
        state, dt=dt, width=width, intruder=body, intruder_position=centre,
        intruder_velocity=(speed, 0.0), numerics=Numerics(threads=1, backend=backend),
    )  # fmt: skip


def time_batch(sims: list[Simulation], steps: int, warmup: int) -> dict[str, float]:
    """Wall time of ``steps`` steps of all ``sims`` in one batch, after ``warmup`` steps."""
    from numba import cuda

    from graindrag.batch import run_batch

    run_batch(sims, warmup)
    cuda.synchronize()
    r0 = sum(s.rebuilds for s in sims)
    t0 = time.perf_counter()
    errors = run_batch(sims, steps)
    cuda.synchronize()
    wall = time.perf_counter() - t0
    if any(errors):
        raise RuntimeError(f"a system blew up: {[str(e) for e in errors if e]}")
    grains = sum(s.state.n for s in sims)
    return {
        "batch": len(sims),
        "grains": grains,
        "steps": steps,
        "wall_s": wall,
        "particle_steps_per_s": grains * steps / wall,
        "rebuilds_per_100_steps": 100.0 * (sum(s.rebuilds for s in sims) - r0) / len(sims) / steps,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=31276)
    ap.add_argument("--width", type=float, default=1.0, help="container width (m)")
    ap.add_argument("--batches", default="1,8,32,80", help="batch sizes, comma separated")
    ap.add_argument("--steps", type=int, default=0, help="timed steps (default: by size)")
    ap.add_argument("--warmup", type=int, default=20)
    ap.add_argument("--cpu-steps", type=int, default=300)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None, help="also write the JSON here, after every stage")
    args = ap.parse_args(argv)
    from numba import cuda

    simulator = os.environ.get("NUMBA_ENABLE_CUDASIM", "0") == "1"
    card = "CUDA simulator" if simulator else cuda.get_current_device().name
    if isinstance(card, bytes):
        card = card.decode()
    out: dict[str, object] = {"card": card, "simulator": simulator, "host": platform.node()}
    log = sys.stderr

    def save() -> None:
        if args.out:
            with open(args.out, "w") as fh:
                json.dump(out, fh, indent=1)

    # correctness on the first state: forces GPU vs CPU
    cpu = lattice_sim(args.grains, args.width, 0, "cpu")
    gpu = lattice_sim(args.grains, args.width, 0, "cuda")
    t0 = time.perf_counter()
    cpu._advance(0)
    print(f"cpu compile+forces {time.perf_counter() - t0:.1f} s", file=log)
    t0 = time.perf_counter()
    gpu._advance(0)
    print(f"gpu compile+forces {time.perf_counter() - t0:.1f} s", file=log)
    f_cpu = cpu.frc[:, np.argsort(cpu.state.ids, kind="stable")]
    out["force_max_rel_diff_vs_cpu"] = float(np.abs(f_cpu - gpu.frc).max() / np.abs(f_cpu).max())
    counts = contact_counts(cpu.state.dyn, cpu.state.prop, cpu.pairs, cpu.seg)
    n_pairs = int(cpu.seg[:, 1].sum() - cpu.seg[:, 0].sum())
    out.update(
        grains_per_system=cpu.state.n,
        dt=cpu.dt,
        contacts_per_grain=float(np.mean(counts)),
        neighbors_per_grain=2.0 * n_pairs / cpu.state.n,
    )

    # CPU engine, 1 thread, same machine
    sim = cpu.copy(threads=1)
    sim.run(args.warmup)
    t0 = time.perf_counter()
    sim.run(args.cpu_steps)
    wall = time.perf_counter() - t0
    cpu_rate = sim.state.n * args.cpu_steps / wall
    out["cpu_1thread"] = {"steps": args.cpu_steps, "wall_s": wall, "particle_steps_per_s": cpu_rate}
    print(f"cpu 1 thread: {cpu_rate:.3g} particle-steps/s", file=log)
    results: list[dict[str, float]] = []
    out["gpu"] = results
    save()

    for b in [int(v) for v in args.batches.split(",") if v]:
        sims = [lattice_sim(args.grains, args.width, seed, "cuda") for seed in range(b)]
        steps = args.steps or max(50, int(3e8 / (b * args.grains)))
        res = time_batch(sims, steps, args.warmup)
        res["speedup_vs_cpu_1thread"] = res["particle_steps_per_s"] / cpu_rate
        results.append(res)
        print(
            f"batch {b}: {res['particle_steps_per_s']:.3g} particle-steps/s "
            f"({res['speedup_vs_cpu_1thread']:.1f}x cpu), {steps} steps in {res['wall_s']:.2f} s",
            file=log,
        )
        del sims
        save()
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
