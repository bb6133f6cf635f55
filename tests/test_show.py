"""``graindrag show``: a stored run's summary and configuration; a study's runs and states."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import graindrag
from graindrag.cli import app
from graindrag.study.spec import StudySpec, run_name
from graindrag.study.sweep import write_spec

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
    params = {k: TINY[k] for k in ("grains", "width", "travel")}
    spec = StudySpec(name="tiny", speeds=[1.0], depths=[0.015], seeds=[4, 5, 6], params=params)
    write_spec(spec, tmp_path)
    runs = tmp_path / "runs"
    runs.mkdir()
    names = [run_name(p) for p in spec.points()]
    shutil.copy(result.path, runs / names[0])  # seed 4: the same config, complete
    (runs / (names[1] + ".ckpt")).write_bytes(b"interrupted")  # seed 5: a checkpoint
    shown = _json([str(tmp_path)])
    states = {r["seed"]: r["state"] for r in shown["runs"]}
    assert states == {4: "done", 5: "partial", 6: "missing"}
    assert (shown["done"], shown["partial"], shown["missing"]) == (1, 1, 0 + 1)
    res = CliRunner().invoke(app, ["show", str(tmp_path)])
    assert res.exit_code == 0 and names[2] in res.output and "1 done" in res.output
