"""Two circles in tandem and side by side at 103 cm/s: the runs, the table and the figure of
docs/bodies.md.

    python docs/bodies/make_figures.py [--runs DIR] [--seeds 0 1 2]

Runs go to DIR (default ``bodies-runs`` in the working directory; a finished run is read
back, not redone, so a killed script continues where it stopped). Writes
``docs/bodies/bodies.json`` (every run's means and errors, and the per-spacing means over
seeds) and ``docs/bodies/bodies.png``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

import graindrag
from graindrag.config import BodySpec, RunConfig
from graindrag.overrides import config_from_overrides

HERE = Path(__file__).resolve().parent
D = 0.0254  # the paper's intruder diameter
DEPTH = 0.075
SPACINGS = (1.5, 2.0, 3.0, 4.0, 6.0)  # centre-to-centre, in diameters
SIDE_SPACINGS = (1.5, 2.0, 3.0, 4.0, 5.5)  # one above the other: 6 D would near the floor
LONE_AT_LEADER = (3.0, 6.0)  # the leader's reference: a lone circle on the leader's track
START = 1.5 * D
# a 50 cm box with a bed 24.5 cm deep: the lower body of the widest side-by-side pair (21.5
# cm) stays more than two grain diameters off the floor; 25 cm of travel, 10 cm transient
BASE = {"grains": 13000, "width": 0.5, "travel": 0.25, "threads": 1, "speed": 1.03}


def config(seed: int, depth: float, body: dict | None = None, start: float = START) -> RunConfig:
    """The intruder at ``depth`` starting at ``start``; ``body``: a second circle's drag
    table (start_x, depth)."""
    cfg = config_from_overrides(None, **BASE, seed=seed, depth=depth,
                                **{"drag.start_x": start})  # fmt: skip
    if body is None:
        return cfg
    return RunConfig.model_validate({**cfg.model_dump(exclude_unset=True),
                                     "body": [BodySpec(drag=body).model_dump()]})  # fmt: skip


def cases(seed: int) -> dict[str, RunConfig]:
    """Every run of one seed, by name."""
    out = {"single": config(seed, DEPTH)}
    for s, side in zip(SPACINGS, SIDE_SPACINGS, strict=True):
        out[f"tandem-{s:g}"] = config(seed, DEPTH, {"start_x": START + s * D, "depth": DEPTH})
        out[f"side-{side:g}"] = config(seed, DEPTH, {"start_x": START, "depth": DEPTH + side * D})
        out[f"single-{side:g}"] = config(seed, DEPTH + side * D)
    for s in LONE_AT_LEADER:  # a lone circle started where the leader starts
        out[f"lone-{s:g}"] = config(seed, DEPTH, start=START + s * D)
    return out


KEYS = ("drag_mean", "drag_sem", "lift_mean", "lift_sem", "body1_drag_mean", "body1_drag_sem",
        "body1_lift_mean", "body1_lift_sem", "cpu_s", "grains", "steps")  # fmt: skip


def run_all(runs: Path, seeds: list[int]) -> list[dict]:
    rows = []
    for seed in seeds:
        for name, cfg in cases(seed).items():
            out = runs / f"{name}-s{seed}.nc"
            res = graindrag.run(cfg, out=out, cache=runs / "beds", resume=True)
            s = res.summary
            rows.append({"case": name, "seed": seed,
                         **{k: float(s[k]) for k in KEYS if k in s}})  # fmt: skip
            print(json.dumps(rows[-1]), flush=True)
    return rows


def pooled(rows: list[dict], case: str, key: str) -> tuple[float, float]:
    """Mean over seeds and its error (scatter of the seeds / sqrt(n); one seed: its SE)."""
    vals = [r[key] for r in rows if r["case"] == case and key in r]
    if not vals:
        return math.nan, math.nan
    if len(vals) == 1:
        sem = [r[key.replace("_mean", "_sem")] for r in rows if r["case"] == case][0]
        return vals[0], sem
    return float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(len(vals)))


def summarise(rows: list[dict]) -> dict:
    single = pooled(rows, "single", "drag_mean")
    table = []
    ref_up = pooled(rows, "single", "lift_mean")
    for s in SPACINGS:
        trail = pooled(rows, f"tandem-{s:g}", "drag_mean")
        lead = pooled(rows, f"tandem-{s:g}", "body1_drag_mean")
        row = {"spacing": s, "tandem_trailing_drag": trail, "tandem_leading_drag": lead,
               "shielding": 1.0 - trail[0] / single[0]}  # fmt: skip
        if s in LONE_AT_LEADER:
            row["lone_on_leader_track_drag"] = pooled(rows, f"lone-{s:g}", "drag_mean")
        table.append(row)
    side = []
    for s in SIDE_SPACINGS:
        up_l = pooled(rows, f"side-{s:g}", "lift_mean")
        lo_l = pooled(rows, f"side-{s:g}", "body1_lift_mean")
        ref_lo = pooled(rows, f"single-{s:g}", "lift_mean")
        side.append({
            "spacing": s,
            "upper_drag": pooled(rows, f"side-{s:g}", "drag_mean"),
            "lower_drag": pooled(rows, f"side-{s:g}", "body1_drag_mean"),
            "single_lower_drag": pooled(rows, f"single-{s:g}", "drag_mean"),
            "upper_lift": up_l, "lower_lift": lo_l,
            "single_upper_lift": ref_up, "single_lower_lift": ref_lo,
            "upper_lift_change": up_l[0] - ref_up[0],
            "upper_lift_change_err": math.hypot(up_l[1], ref_up[1]),
            "lower_lift_change": lo_l[0] - ref_lo[0],
            "lower_lift_change_err": math.hypot(lo_l[1], ref_lo[1]),
        })  # fmt: skip
    return {"single_drag": single, "single_lift": pooled(rows, "single", "lift_mean"),
            "tandem": table, "side": side, "runs": rows,
            "cpu_s_total": float(sum(r.get("cpu_s", 0.0) for r in rows))}  # fmt: skip


def figure(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, sd = summary["tandem"], summary["side"]
    s = [r["spacing"] for r in t]
    f0 = summary["single_drag"][0]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for key, label, mark in (("tandem_trailing_drag", "trailing", "o"),
                             ("tandem_leading_drag", "leading", "s")):  # fmt: skip
        a.errorbar(s, [r[key][0] / f0 for r in t], [r[key][1] / f0 for r in t], marker=mark,
                   label=label, capsize=3)  # fmt: skip
    lone = [r for r in t if "lone_on_leader_track_drag" in r]
    a.errorbar([r["spacing"] for r in lone],
               [r["lone_on_leader_track_drag"][0] / f0 for r in lone],
               [r["lone_on_leader_track_drag"][1] / f0 for r in lone], marker="x", ls="none",
               color="k", capsize=3, label="alone, on the leader's track")  # fmt: skip
    a.axhline(1.0, color="0.5", lw=0.8)
    a.set(xlabel="centre spacing / D", ylabel="drag / single-body drag", title="tandem")
    a.legend()
    ss = [r["spacing"] for r in sd]
    for key, label, mark in (("upper_lift_change", "upper", "o"),
                             ("lower_lift_change", "lower", "s")):  # fmt: skip
        b.errorbar(ss, [r[key] for r in sd], [r[key + "_err"] for r in sd], marker=mark,
                   label=label, capsize=3)  # fmt: skip
    b.axhline(0.0, color="0.5", lw=0.8)
    b.set(xlabel="vertical centre spacing / D", ylabel="lift - single-body lift (N)",
          title="side by side (one above the other)")  # fmt: skip
    b.legend()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("bodies-runs"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args()
    args.runs.mkdir(parents=True, exist_ok=True)
    rows = run_all(args.runs, args.seeds)
    summary = summarise(rows)
    (HERE / "bodies.json").write_text(json.dumps(summary, indent=1) + "\n")
    figure(summary, HERE / "bodies.png")


if __name__ == "__main__":
    main()
