"""``graindrag show``: a stored run's summary and configuration; a study's runs and states."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import graindrag
from graindrag.checkpoint import save_checkpoint
from graindrag.cli import app
from graindrag.study.spec import StudySpec
from graindrag.study.sweep import RunState, cpu_left, plan, write_spec

TINY = {"grains": 400, "width": 0.08, "travel": 0.02, "depth": 0.015, "speed": 1.0,
        "threads": 1, "seed": 4}  # fmt: skip


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> graindrag.RunResult:
    root = tmp_path_factory.mktemp("show")
    return graindrag.run(**TINY, cache=root / "beds", out=root / "run.nc")


def _json(args: list[str]) -> dict:
    res = CliRunner().invoke(app, ["show", *args, "--json"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1
    return json.loads(lines[0])


def test_show_a_result_file(result: graindrag.RunResult) -> None:
    shown = _json([str(result.path)])
    config = shown.pop("config")
    expected = {k: v for k, v in result.summary.items() if k != "output"}
    numbers = {k: v for k, v in expected.items() if isinstance(v, (int, float))}
    words = {k: v for k, v in expected.items() if k not in numbers}
    assert words  # the motion mode, far-field mode, ...: text, compared exactly
    assert {k: shown[k] for k in words} == words
    assert {k: shown[k] for k in numbers} == pytest.approx(numbers, rel=1e-12)
    assert shown["output"] == str(result.path)
    assert config["drag.speed"] == 1.0 and config["bed.grains"] == 400
    assert config["intruder.shape"] == "circle" and config["drag.start_x"] == "default"
    res = CliRunner().invoke(app, ["show", str(result.path)])
    assert res.exit_code == 0
    assert "drag_mean" in res.output and "configuration" in res.output
    assert "contact.mu_intruder" in res.output


def test_show_refuses_what_it_cannot_read(tmp_path: Path) -> None:
    (tmp_path / "junk.nc").write_bytes(b"not netcdf")
    res = CliRunner().invoke(app, ["show", str(tmp_path / "junk.nc")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    res = CliRunner().invoke(app, ["show", str(tmp_path)])
    assert res.exit_code == 2 and "without study.json" in res.output


def test_show_a_study_directory(result: graindrag.RunResult, tmp_path: Path) -> None:
    """States, notes and the share of the work done: a complete run counts whole, a
    checkpoint by the share of its drag steps, an unusable checkpoint or a missing run not
    at all (all runs here have the same estimated cost, so the shares average)."""
    params = {k: TINY[k] for k in ("grains", "width", "travel")}
    seeds = [4, 5, 6, 7, 8]
    spec = StudySpec(name="tiny", speeds=[1.0], depths=[0.015], seeds=seeds, params=params)
    write_spec(spec, tmp_path)
    runs = tmp_path / "runs"
    runs.mkdir()
    tasks = plan(spec, tmp_path)
    names = [t.name for t in tasks]
    shutil.copy(result.path, runs / names[0])  # seed 4: the same config, complete
    (runs / (names[1] + ".ckpt")).write_bytes(b"interrupted")  # seed 5: unreadable
    # seed 6: a checkpoint of its config 30% into the drag; seed 7: one of another config
    partway = {"plan": {"start_step": 1000, "steps": 400}, "sim": {"step": 1120}}
    save_checkpoint(runs / (names[2] + ".ckpt"), {"config": tasks[2].config.model_dump_json(),
                                                  **partway})  # fmt: skip
    save_checkpoint(runs / (names[3] + ".ckpt"), {"config": "{}", **partway})
    shown = _json([str(tmp_path)])
    states = {r["seed"]: (r["state"], r["progress"]) for r in shown["runs"]}
    assert states == {4: ("done", 1.0), 5: ("partial", 0.0), 6: ("partial", pytest.approx(0.3)),
                      7: ("partial", 0.0), 8: ("missing", 0.0)}  # fmt: skip
    notes = {r["seed"]: r["note"] for r in shown["runs"]}
    assert "not a graindrag checkpoint" in notes[5] and "starts the run afresh" in notes[5]
    assert notes[6].startswith("checkpoint at 30% of the drag, written 0 min ago")
    assert "another configuration" in notes[7] and notes[8] is None
    assert (shown["done"], shown["partial"], shown["missing"]) == (1, 3, 1)
    assert shown["work_done"] == pytest.approx((1.0 + 0.3) / 5)
    # the rest at the one finished run's CPU per particle-step: 0.7 + 3 runs' worth
    cpu = float(graindrag.read_result(result.path).attrs["cpu_s"])
    assert shown["cpu_s_left"] == pytest.approx(3.7 * cpu, rel=1e-9)
    res = CliRunner().invoke(app, ["show", str(tmp_path)])
    assert res.exit_code == 0 and names[4] in res.output
    assert "1 done, 3 partial, 1 missing; 26.0% of the work done" in res.output
    assert "CPU core-hours left" in res.output


def test_cpu_left_prices_each_run_at_its_speed(tmp_path: Path) -> None:
    """A finished run at 1 m/s took 2 CPU s per unit of estimated work, one at 2 m/s 1 CPU s:
    the missing run at each of those speeds is priced at its speed's rate, the two at 3 m/s
    at the rate of all finished runs; before any run is done there is no estimate."""
    params = {k: TINY[k] for k in ("grains", "width", "travel")}
    spec = StudySpec(name="tiny", speeds=[1.0, 2.0, 3.0], depths=[0.015], seeds=[1, 2],
                     params=params)  # fmt: skip
    tasks = {(t.point.speed, t.point.seed): t for t in plan(spec, tmp_path)}
    runs = {key: RunState(task, "missing", None, 0.0) for key, task in tasks.items()}
    assert math.isnan(cpu_left(list(runs.values())))
    cost = {k: t.cost for k, t in tasks.items()}
    runs[1.0, 1] = runs[1.0, 1]._replace(state="done", progress=1.0, cpu_s=2.0 * cost[1.0, 1])
    runs[2.0, 1] = runs[2.0, 1]._replace(state="done", progress=1.0, cpu_s=1.0 * cost[2.0, 1])
    overall = (2.0 * cost[1.0, 1] + cost[2.0, 1]) / (cost[1.0, 1] + cost[2.0, 1])
    expected = 2.0 * cost[1.0, 2] + 1.0 * cost[2.0, 2] + overall * (cost[3.0, 1] + cost[3.0, 2])
    assert cpu_left(list(runs.values())) == pytest.approx(expected, rel=1e-12)


def test_show_counts_only_the_cells_the_sweeps_asked_for(tmp_path: Path) -> None:
    """Two sweeps of one study into one directory, one shape at two speeds, another at a
    third: the 3 x 2 cells of the axes' product hold 3 that no sweep asked for, which
    show does not count (nor price in the work done)."""
    params = {k: TINY[k] for k in ("grains", "width", "travel")}
    base = {"name": "tiny", "depths": [0.015], "seeds": [4], "params": params}
    first = StudySpec(shapes=["circle"], speeds=[1.0, 2.0], **base)
    second = StudySpec(shapes=["half_circle"], speeds=[3.0], **base)
    write_spec(first, tmp_path)
    write_spec(second, tmp_path)
    shown = _json([str(tmp_path)])
    asked = {(p.shape, p.speed) for p in [*first.points(), *second.points()]}
    assert {(r["shape"], r["speed"]) for r in shown["runs"]} == asked
    assert (shown["done"], shown["partial"], shown["missing"]) == (0, 0, 3)
    assert shown["work_done"] == 0.0 and shown["cpu_s_left"] is None
    res = CliRunner().invoke(app, ["show", str(tmp_path)])
    assert res.exit_code == 0 and "0 done, 0 partial, 3 missing" in res.output


def test_show_reads_a_study_json_older_than_sweeps(tmp_path: Path) -> None:
    """A record without ``sweeps`` is the product of its axes, as show counted it before."""
    params = {k: TINY[k] for k in ("grains", "width", "travel")}
    spec = StudySpec(name="tiny", shapes=["circle", "half_circle"], speeds=[1.0, 2.0],
                     depths=[0.015], params=params)  # fmt: skip
    data = spec.model_dump(mode="json")
    del data["sweeps"]
    (tmp_path / "study.json").write_text(json.dumps(data, indent=2))
    shown = _json([str(tmp_path)])
    assert (shown["done"], shown["partial"], shown["missing"]) == (0, 0, 4)
