"""Where a study run's CPU time goes, beside the bare step on the same state (a script).

Takes one run of a study preset (default: paper-speed at the quick scale, circle, 1.236 m/s,
7.5 cm deep, seed 0), loads its bed from the cache (settling it first if needed) and times, in
CPU seconds of this process (``process_time``, which a busy machine does not stretch):

- ``first_run_extra_s``: what the first run in a fresh process pays beyond the next ones
  (loading the compiled kernels from Numba's cache, imports), once per Dask worker;
- ``prepare_s``: bed loading, carving the intruder in and the relaxation;
- ``drag_loop_s``: the drag phase with its measurements (the run's ``drag_cpu_s``);
- ``dataset_s``: building the result dataset and summary;
- ``write_s``: writing the NetCDF file (outside the run's ``cpu_s``);
- ``bare_step_s``: the same number of drag steps from the same relaxed state with nothing
  attached, so ``drag_loop_s - bare_step_s`` is the measurements' cost.

``--json`` prints one line with these, ``particle_steps_per_s_end_to_end`` (grains x steps
over the run's whole CPU time including the write), ``particle_steps_per_s_bare`` and their
ratio ``end_to_end_fraction_of_bare`` (issue 10 asks for 0.8 or more).

    python benchmarks/study_overhead.py [--preset paper-speed] [--scale quick]
        [--shape circle] [--speed 1.236] [--depth 0.075] [--seed 0] [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from graindrag.experiment import DragExperiment
from graindrag.study.spec import preset_spec


def _cpu() -> float:
    return time.process_time()


def one_run(exp: DragExperiment, out: Path) -> dict[str, float]:
    """CPU seconds of each phase of one run of ``exp`` written to ``out``."""
    c0 = _cpu()
    result = exp.run(out=out)
    total = _cpu() - c0
    s = result.summary
    c0 = _cpu()
    sim, _, _ = exp.prepare()
    prepare = _cpu() - c0
    bare = sim.copy(threads=1, intruder_velocity=(exp.cfg.drag.speed, 0.0))
    c0 = _cpu()
    bare.run(int(s["steps"]))
    bare_s = _cpu() - c0
    return {
        "total_s": total,
        "cpu_s": float(s["cpu_s"]),
        "prepare_s": prepare,
        "drag_loop_s": float(s["drag_cpu_s"]),
        "dataset_s": float(s["cpu_s"]) - prepare - float(s["drag_cpu_s"]),
        "write_s": total - float(s["cpu_s"]),
        "bare_step_s": bare_s,
        "particle_steps": float(s["grains"]) * float(s["steps"]),
        "dt": float(s["dt"]),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper-speed")
    ap.add_argument("--scale", default="quick")
    ap.add_argument("--shape", default="circle")
    ap.add_argument("--speed", type=float, default=1.236, help="m/s, one of the preset's")
    ap.add_argument("--depth", type=float, default=0.075, help="m, one of the preset's")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs; medians reported")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    spec = preset_spec(args.preset, args.scale)
    points = [
        p
        for p in spec.points()
        if p.shape == args.shape
        and abs(p.speed - args.speed) < 1e-9
        and abs(p.depth - args.depth) < 1e-9
        and p.seed == args.seed
    ]
    if not points:
        speeds = sorted({p.speed for p in spec.points()})
        depths = sorted({p.depth for p in spec.points()})
        ap.error(f"no such run in {args.preset} ({args.scale}): speeds {speeds}, depths {depths}")
    cfg = spec.config(points[0])
    cfg = cfg.model_copy(update={"numerics": cfg.numerics.model_copy(update={"threads": 1})})
    exp = DragExperiment(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        exp.prepare()  # settles the bed into the cache if it is not there yet
        c0 = _cpu()
        first = exp.run(out=Path(tmp) / "first.nc")
        first_total = _cpu() - c0
        runs = [one_run(exp, Path(tmp) / f"run{i}.nc") for i in range(max(1, args.repeat))]
    med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    steps = med["particle_steps"]
    out: dict[str, Any] = {
        "preset": args.preset,
        "scale": args.scale,
        "shape": args.shape,
        "speed": args.speed,
        "depth": args.depth,
        "grains": int(first.summary["grains"]),
        "steps": int(first.summary["steps"]),
        "dt": med["dt"],
        "repeat": len(runs),
        "first_run_extra_s": first_total - med["total_s"],
        **{k: med[k] for k in ("prepare_s", "drag_loop_s", "dataset_s", "write_s")},
        "bare_step_s": med["bare_step_s"],
        "measurement_s": med["drag_loop_s"] - med["bare_step_s"],
        "particle_steps_per_s_end_to_end": steps / med["total_s"],
        "particle_steps_per_s_drag_loop": steps / med["drag_loop_s"],
        "particle_steps_per_s_bare": steps / med["bare_step_s"],
    }
    out["end_to_end_fraction_of_bare"] = (
        out["particle_steps_per_s_end_to_end"] / out["particle_steps_per_s_bare"]
    )
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{out['grains']} grains, {out['steps']} steps, dt {out['dt']:.3g} s (CPU seconds)")
        for key in ("first_run_extra_s", "prepare_s", "drag_loop_s", "bare_step_s",
                    "measurement_s", "dataset_s", "write_s"):  # fmt: skip
            print(f"  {key:20s} {out[key]:8.2f}")
        print(
            f"  end to end {out['particle_steps_per_s_end_to_end']:.3e} particle-steps/s, "
            f"bare step {out['particle_steps_per_s_bare']:.3e}: "
            f"{out['end_to_end_fraction_of_bare']:.0%}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
