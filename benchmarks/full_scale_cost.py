"""Projected cost of the paper's two designs at full scale, from measured probe runs.

Probe runs are full-scale drags (the paper's 100 cm box and 31,276-grain bed, cached bed,
1 thread) of the slow, middle and fast speed classes, whose end-to-end CPU time (``cpu_s``)
is recorded. Each run's cost is modelled as ``cpu = a + b * particle_steps`` (a: bed load,
carving, relaxation, measurement set-up and output; b: the cost of one grain-step of the drag),
fitted by least squares over the probes. The designs (``paper-speed``: 3 shapes x 16 speeds x 3
depths x 5 seeds; ``paper-depth``: 3 x 3 x 10 x 5 on 46,900 grains) are then summed run by run
with their exact step counts, once for the final defaults and once for the baseline
(``dt_fraction`` 50, live far field), plus one bed settling per seed and bed size.

The probes are read from ``--probes`` (JSON lines with ``speed``, ``steps``, ``grains``,
``cpu_s``, ``dt``, ``far_field``: e.g. the live runs of ``benchmarks/far_field.py`` or
``--run`` to make them here). ``factor_frozen`` is the measured CPU ratio live/frozen of the
paired far-field runs in the same file (1 when the final default is live: then it is reported
as ``frozen_speedup_measured`` only).

    python benchmarks/full_scale_cost.py --probes DIR/runs.jsonl [--settle-cpu-s S] --json
    python benchmarks/full_scale_cost.py --study SPEED_DIR [--study DEPTH_DIR] --json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from graindrag.config import RunConfig
from graindrag.experiment import drag_dt
from graindrag.study.spec import preset_spec


def design_steps(preset: str, fraction: float | None) -> tuple[float, int, int]:
    """(particle-steps, runs, grains) of a preset at full scale with ``dt_fraction``."""
    spec = preset_spec(preset, "full")
    total = 0.0
    runs = 0
    grains = 0
    for point in spec.points():
        cfg = spec.config(point)
        if fraction is not None:
            cfg = RunConfig.model_validate(
                cfg.model_dump() | {"numerics": {**cfg.numerics.model_dump(),
                                                 "dt_fraction": fraction}}
            )  # fmt: skip
        steps = math.ceil(cfg.resolved_travel() / (cfg.drag.speed * drag_dt(cfg)))
        total += float(cfg.bed.grains) * steps
        runs += 1
        grains = cfg.bed.grains
    return total, runs, grains


def study_probes(studies: list[Path]) -> tuple[list[dict], dict[int, float]]:
    """Probe rows from the finished run files of full-scale studies (``--study``), and the
    mean CPU seconds of their settled beds by grain count."""
    import xarray as xr

    from graindrag.io import ENGINE, list_results

    rows = []
    settles: dict[int, list[float]] = {}
    for study in studies:
        for path in list_results(study / "runs"):  # complete result files only
            with xr.open_dataset(path, engine=ENGINE) as ds:
                a = dict(ds.attrs)
            rows.append({
                "key": f"{study.name}/{path.stem}/{a.get('far_field', 'live')}",
                **{k: a[k] for k in ("speed", "steps", "grains", "cpu_s", "dt") if k in a},
                "far_field": a.get("far_field", "live"),
                **({"moving_fraction_mean": a["moving_fraction_mean"]}
                   if "moving_fraction_mean" in a else {}),
            })  # fmt: skip
        for p in (study / "beds").glob("settle-*.json"):
            rec = json.loads(p.read_text())
            if "cpu_s" in rec:
                settles.setdefault(int(rec["grains"]), []).append(float(rec["cpu_s"]))
    return rows, {g: float(np.mean(v)) for g, v in settles.items()}


def settle_cpu_s(grains: int, measured: dict[int, float], per_31276: float | None) -> float:
    """CPU seconds to settle one bed of ``grains``: measured at that size if a study settled
    one (a taller bed settles longer, so sizes are not scaled into each other), else
    ``per_31276`` (or the measured beds, else 600 s) scaled by the number of grains."""
    if per_31276 is None and grains in measured:
        return measured[grains]
    if per_31276 is None:
        scaled = [cpu * 31276 / g for g, cpu in measured.items()]
        per_31276 = float(np.mean(scaled)) if scaled else 600.0
    return per_31276 * grains / 31276


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    source = ap.add_mutually_exclusive_group(required=True)
    source.add_argument("--probes", help="JSON lines of full-scale probe runs")
    source.add_argument(
        "--study",
        action="append",
        help="a full-scale study directory: its finished runs (repeat for several)",
    )
    ap.add_argument("--settle-cpu-s", type=float, default=None,
                    help="CPU seconds to settle one 31,276-grain bed, scaled by grains for "
                         "the other (default: the studies' measured settle-*.json per bed "
                         "size, else 600)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.study:
        rows, measured_settle = study_probes([Path(p) for p in args.study])
    else:
        rows = [json.loads(line) for line in Path(args.probes).read_text().splitlines() if line]
        measured_settle = {}
    live = [r for r in rows if r.get("far_field", "live") == "live" and "cpu_s" in r]
    x = np.array([r["grains"] * r["steps"] for r in live], dtype=float)
    y = np.array([r["cpu_s"] for r in live])
    if x.size < 2 or x.max() < 2 * x.min():
        ap.error(
            f"{x.size} live probe run(s) spanning a factor {x.max() / max(x.min(), 1):.2f} in "
            "grain-steps: the cost model needs runs of at least two speed classes (2x apart)"
        )
    design = np.column_stack([np.ones_like(x), x])
    (a, b), *_ = np.linalg.lstsq(design, y, rcond=None)
    pairs = {}
    for r in rows:
        k = r["key"].rsplit("/", 1)[0]
        pairs.setdefault(k, {})[r.get("far_field", "live")] = r["cpu_s"]
    ratios = [p["live"] / p["frozen"] for p in pairs.values() if "live" in p and "frozen" in p]
    frozen_speedup = float(np.exp(np.mean(np.log(ratios)))) if ratios else math.nan
    final_fraction = RunConfig().numerics.dt_fraction
    final_frozen = RunConfig().numerics.far_field == "frozen"
    out: dict[str, float | int | str] = {}
    hours = {}
    for preset, tag in (("paper-speed", "speed"), ("paper-depth", "depth")):
        for label, fraction in (("final", final_fraction), ("baseline", 50.0)):
            ps, runs, grains = design_steps(preset, fraction)
            settle = 5 * settle_cpu_s(grains, measured_settle, args.settle_cpu_s)
            drag = runs * a + b * ps
            if label == "final" and final_frozen:
                drag /= frozen_speedup
            hours[(tag, label)] = (drag + settle) / 3600.0
    out["speed_design_core_hours"] = hours[("speed", "final")]
    out["depth_design_core_hours"] = hours[("depth", "final")]
    out["baseline_speed_design_core_hours"] = hours[("speed", "baseline")]
    out["baseline_depth_design_core_hours"] = hours[("depth", "baseline")]
    total_final = hours[("speed", "final")] + hours[("depth", "final")]
    total_base = hours[("speed", "baseline")] + hours[("depth", "baseline")]
    ps_final = sum(design_steps(p, final_fraction)[0] for p in ("paper-speed", "paper-depth"))
    ps_base = sum(design_steps(p, 50.0)[0] for p in ("paper-speed", "paper-depth"))
    out["factor_dt"] = ps_base / ps_final
    out["factor_frozen"] = frozen_speedup if final_frozen else 1.0
    out["frozen_speedup_measured"] = frozen_speedup
    out["factor_overhead"] = 1.0  # study overheads: see docs/performance.md (not closed yet)
    out["factor_total"] = total_base / total_final
    out["moving_fraction_mean"] = float(np.mean(
        [r["moving_fraction_mean"] for r in rows if r.get("far_field") == "frozen"]
    )) if any(r.get("far_field") == "frozen" for r in rows) else 1.0  # fmt: skip
    out["cost_model_a_s"] = float(a)
    out["cost_model_b_s_per_particle_step"] = float(b)
    out["probes"] = len(live)
    out["dt_fraction"] = final_fraction
    out["far_field"] = "frozen" if final_frozen else "live"
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
