"""The one CLI helper: flags, --config and --set merged the same way by every command; shared
--json/--quiet/--set/--config help; --out for files and --out-dir for folders (the old
folder --out still works, with a deprecation note); the run flags of sweep; impact --resume;
rft calibrate --quiet."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

import graindrag.cli as cli
from graindrag import cli_options as opts
from graindrag.cli import app
from graindrag.config import RunConfig
from graindrag.overrides import InputError, build_config, load_toml, parse_sets

#: Commands that run simulations: each takes --json and --quiet.
RUNNING = [["run"], ["demo"], ["impact"], ["sweep"], ["rft", "calibrate"]]
#: Commands whose output is a folder: --out-dir, and the hidden old --out.
FOLDER_COMMANDS = [["demo"], ["plot"], ["sweep"], ["figures"], ["export-study"]]
#: Commands whose --out is a file, as before.
FILE_COMMANDS = [["run"], ["export"], ["impact"], ["movie"], ["rft", "calibrate"]]


def _commands() -> dict[str, Any]:
    """Every leaf command of the app by its full name ("run", "rft calibrate" ...).

    Typer may bring its own copy of click, so groups and options are told apart by what
    they have, not by click's classes."""
    out: dict[str, Any] = {}

    def walk(group: Any, prefix: str) -> None:
        ctx = typer.Context(group)
        for name in group.list_commands(ctx):
            cmd = group.get_command(ctx, name)
            full = f"{prefix} {name}".strip()
            if hasattr(cmd, "list_commands"):
                walk(cmd, full)
            else:
                out[full] = cmd

    walk(typer.main.get_command(app), "")
    assert {"run", "sweep", "rft calibrate", "rft predict"} <= set(out)
    return out


def _option(cmd: Any, flag: str) -> Any:
    for p in cmd.params:
        if p.param_type_name == "option" and flag in p.opts:
            return p
    return None


def _help(args: list[str]) -> str:
    res = CliRunner().invoke(app, [*args, "--help"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    return res.output


# ------------------------------------------------------ --help (the Show list: test_cli)
@pytest.mark.parametrize(
    ("args", "flags"),
    [
        (["sweep"], ["--threads", "--grains", "--width", "--travel", "--backend",
                     "--snapshot-every", "--cache-dir", "--out-dir", "--json", "--quiet", "--set"]),
        (["impact"], ["--json", "--diameter", "--dt", "--config", "--set", "--out"]),
        (["rft", "calibrate"], ["--json", "--out"]),
        (["rft", "validate"], ["--json"]),
        (["demo"], ["--out-dir", "--json", "--quiet"]),
        (["plot"], ["--out-dir"]),
        (["figures"], ["--out-dir"]),
        (["export-study"], ["--out-dir"]),
    ],
)  # fmt: skip
def test_help_lists_the_flags(args: list[str], flags: list[str]) -> None:
    text = _help(args)
    for flag in flags:
        assert flag in text, f"{' '.join(args)} --help lacks {flag}"


@pytest.mark.parametrize("args", RUNNING, ids=" ".join)
def test_every_running_command_takes_json_and_quiet(args: list[str]) -> None:
    cmd = _commands()[" ".join(args)]
    assert _option(cmd, "--json") is not None and _option(cmd, "--quiet") is not None


def test_shared_flags_are_described_one_way() -> None:
    helps = {"--json": opts.JSON_HELP, "--quiet": opts.QUIET_HELP, "--set": opts.SET_HELP,
             "--config": opts.CONFIG_HELP}  # fmt: skip
    seen = dict.fromkeys(helps, 0)
    for name, cmd in _commands().items():
        for flag, text in helps.items():
            option = _option(cmd, flag)
            if option is not None:
                assert option.help == text, f"graindrag {name} {flag}: {option.help!r}"
                seen[flag] += 1
    assert seen["--json"] >= 8 and seen["--set"] >= 4 and seen["--config"] >= 3


@pytest.mark.parametrize("args", FOLDER_COMMANDS, ids=" ".join)
def test_folder_commands_take_out_dir_and_hide_the_old_out(args: list[str]) -> None:
    cmd = _commands()[" ".join(args)]
    new, old = _option(cmd, "--out-dir"), _option(cmd, "--out")
    assert new is not None and not new.hidden
    assert old is not None and old.hidden
    assert "--out " not in _help(args).replace("--out-dir", "")


@pytest.mark.parametrize("args", FILE_COMMANDS, ids=" ".join)
def test_file_commands_keep_out(args: list[str]) -> None:
    cmd = _commands()[" ".join(args)]
    option = _option(cmd, "--out")
    assert option is not None and not option.hidden and _option(cmd, "--out-dir") is None


# ------------------------------------------------------------------ one pipeline
def _old_pipeline(flags: dict[str, Any], config: Path | None, sets: list[str]) -> RunConfig:
    """What ``graindrag run`` did before the helper: TOML, flags given, --set, build."""
    flat: dict[str, Any] = load_toml(config) if config else {}
    flat.update({k: v for k, v in flags.items() if v is not None})
    flat.update(parse_sets(sets))
    return build_config(flat, str(config) if config else "the command line")


@pytest.fixture
def toml(tmp_path: Path) -> Path:
    path = tmp_path / "run.toml"
    path.write_text(
        'speed = "50 cm/s"\ngrains = 900\n[contact]\nmu_intruder = 0.3\n[drag]\ndepth = "2 cm"\n'
    )
    return path


CASES = {
    "flags": ({"speed": "1 m/s", "depth": "1.5 cm", "grains": 400, "width": "8 cm",
               "travel": "2 cm", "dt": "auto", "far_field": "frozen", "diameter": "1 cm",
               "threads": 1, "seed": None}, False, []),
    "toml": ({}, True, []),
    "toml, flags and --set": ({"speed": "2 m/s", "seed": 4}, True,
                              ["contact.mu_intruder=0.1", "drag.depth=3 cm"]),
    "motion": ({"motion": "force", "force": "0.3 N, -0.1 N", "lock": "y",
                "measure.snapshot_every": "5 mm", "spin": "2 rad/s"}, False, []),
    "lists in --set": ({}, False, ["intruder.shape=polygon",
                                   "intruder.vertices=[[0,0],[0.01,0],[0,0.01]]"]),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_helper_builds_what_run_built(case: str, toml: Path) -> None:
    flags, use_toml, sets = CASES[case]
    config = toml if use_toml else None
    new = opts.config_from_cli(flags, config=config, sets=sets)
    assert new == _old_pipeline(flags, config, sets)


def test_helper_values_and_precedence(toml: Path) -> None:
    cfg = opts.config_from_cli({"speed": "2 m/s", "seed": 4}, config=toml,
                               sets=["contact.mu_intruder=0.1", "drag.depth=3 cm"])  # fmt: skip
    assert (cfg.drag.speed, cfg.drag.depth, cfg.bed.grains, cfg.bed.seed) == (2.0, 0.03, 900, 4)
    assert cfg.contact.mu_intruder == 0.1
    # one parameter spelled two ways: the later source wins whatever the spelling
    flat = opts.params_from_cli({"drag.speed": "1 m/s"}, sets=["speed=3 m/s"])
    assert flat == {"speed": "3 m/s"}
    cfg = opts.config_from_cli({"speed": "1 m/s"}, config=toml, sets=["drag.speed=4 m/s"],
                               fixed={"motion": "free"})  # fmt: skip
    assert cfg.drag.speed == 4.0 and cfg.drag.motion == "free"


def test_helper_names_the_source_of_an_unknown_key(toml: Path) -> None:
    with pytest.raises(InputError, match=r"unknown key intruder.aspect in --set"):
        opts.config_from_cli({}, config=toml, sets=["intruder.aspect=2"])
    with pytest.raises(InputError, match=r"run.toml \(did you mean 'mu_intruder'"):
        toml.write_text("[contact]\nmu_intruderr = 0.3\n")
        opts.config_from_cli({"speed": "1 m/s"}, config=toml)


def test_run_command_goes_through_the_helper(toml: Path, monkeypatch) -> None:
    got: dict[str, Any] = {}
    monkeypatch.setattr(cli, "execute", lambda cfg, out, **kw: got.update(cfg=cfg, out=out))
    args = ["run", "--config", str(toml), "--speed", "2 m/s", "--set", "drag.depth=3 cm"]
    res = CliRunner().invoke(app, [*args, "--seed", "4"])
    assert res.exit_code == 0, res.output
    expected = _old_pipeline({"speed": "2 m/s", "seed": 4}, toml, ["drag.depth=3 cm"])
    assert got["cfg"] == expected
    assert got["out"] == Path("graindrag-out/circle-V200-D3-s4.nc")


# ------------------------------------------------------------------ impact --resume
def test_impact_passes_resume_and_its_flags(tmp_path: Path, monkeypatch) -> None:
    import graindrag.impact

    calls: list[tuple[RunConfig, dict[str, Any]]] = []

    def fake_impact(cfg: RunConfig, **kw: Any) -> SimpleNamespace:
        calls.append((cfg, kw))
        return SimpleNamespace(summary={"penetration": 0.01, "at_rest": True})

    monkeypatch.setattr(graindrag.impact, "impact", fake_impact)
    out = tmp_path / "drop.nc"
    args = ["impact", "--speed", "1 m/s", "--height", "2 cm", "--grains", "1600", "--width",
            "16 cm", "--diameter", "3 cm", "--dt", "2e-6 s", "--out", str(out), "--json",
            "--quiet", "--set", "drag.travel=0.05"]  # fmt: skip
    res = CliRunner().invoke(app, [*args, "--resume"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1]) == {"penetration": 0.01, "at_rest": True}
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    (cfg, kw), (_, kw_again) = calls
    assert kw["resume"] is True and kw_again["resume"] is False
    assert kw["out"] == out and kw["height"] == pytest.approx(0.02) and kw["speed"] == 1.0
    assert cfg.drag.motion == "free" and cfg.intruder.diameter == pytest.approx(0.03)
    assert cfg.numerics.dt == pytest.approx(2e-6) and cfg.bed.grains == 1600


# ------------------------------------------------------------------ sweep: run flags
def _fake_sweep(monkeypatch) -> dict[str, Any]:
    import graindrag.study.sweep

    got: dict[str, Any] = {}

    def fake(spec: Any, out: Path, **kw: Any) -> SimpleNamespace:
        got.update(spec=spec, out=out, **kw)
        return SimpleNamespace(runs_total=0, runs_done_now=0, runs_skipped=0, failed={},
                               wall_s=0.0, out=out, as_json=lambda: "{}")  # fmt: skip

    monkeypatch.setattr(graindrag.study.sweep, "sweep", fake)
    return got


def test_sweep_applies_the_run_flags_to_every_cell(tmp_path: Path, monkeypatch) -> None:
    got = _fake_sweep(monkeypatch)
    args = ["sweep", "--speeds", "1 m/s,50 cm/s", "--depths", "1.5 cm", "--seeds", "0-1",
            "--grains", "400", "--width", "8 cm", "--travel", "2 cm", "--diameter", "1 cm",
            "--dt", "1e-6 s", "--far-field", "frozen", "--threads", "2", "--snapshot-every",
            "5 mm", "--set", "contact.mu_intruder=0.2", "--backend", "cpu",
            "--cache-dir", str(tmp_path / "beds"), "--out-dir", str(tmp_path / "st"),
            "--quiet"]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "DeprecationWarning" not in res.output
    assert got["out"] == tmp_path / "st" and got["cache"] == tmp_path / "beds"
    configs = got["spec"].check()
    assert len(configs) == 4
    for cfg in configs:
        assert cfg.intruder.diameter == pytest.approx(0.01)
        assert cfg.numerics.dt == pytest.approx(1e-6)
        assert cfg.numerics.far_field == "frozen" and cfg.numerics.threads == 2
        assert cfg.measure.snapshot_every == pytest.approx(0.005)
        assert cfg.contact.mu_intruder == 0.2 and cfg.bed.grains == 400
    # what study.json records: the flags by their run names, as before
    assert got["spec"].params["grains"] == 400 and got["spec"].params["diameter"] == "1 cm"
    assert got["spec"].params["numerics.backend"] == "cpu"


def test_sweep_flags_read_units_like_run(tmp_path: Path, monkeypatch) -> None:
    _fake_sweep(monkeypatch)
    res = CliRunner().invoke(app, ["sweep", "--speeds", "1 m/s", "--depths", "1 cm",
                                   "--dt", "3 cm", "--out-dir", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 2 and "numerics.dt" in res.output
    assert "numerics.dt" in CliRunner().invoke(app, ["run", "--dt", "3 cm"]).output


# ------------------------------------------------------------------ deprecated --out
def test_old_out_of_sweep_still_works_and_warns(tmp_path: Path, monkeypatch) -> None:
    got = _fake_sweep(monkeypatch)
    args = ["sweep", "--speeds", "1 m/s", "--depths", "1.5 cm", "--out", str(tmp_path / "st")]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert got["out"] == tmp_path / "st"
    assert "DeprecationWarning" in res.stderr and "--out-dir" in res.stderr
    both = CliRunner().invoke(app, [*args, "--out-dir", str(tmp_path / "other")])
    assert both.exit_code == 2 and "--out-dir only" in both.output


def test_old_out_of_demo_still_works_and_warns(tmp_path: Path, monkeypatch) -> None:
    import graindrag.plotting

    got: dict[str, Any] = {}
    dataset = object()

    def fake_execute(cfg: RunConfig, out: Path, **kw: Any) -> SimpleNamespace:
        got.update(cfg=cfg, out=out)
        return SimpleNamespace(dataset=dataset)

    monkeypatch.setattr(cli, "execute", fake_execute)
    monkeypatch.setattr(graindrag.plotting, "demo_figure", lambda ds: ds)
    monkeypatch.setattr(graindrag.plotting, "save", lambda fig, stem: [Path(f"{stem}.png")])
    res = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "old"), "--threads", "1"])
    assert res.exit_code == 0, res.output
    assert got["out"] == tmp_path / "old" / "demo.nc" and got["cfg"].numerics.threads == 1
    assert "DeprecationWarning: graindrag demo --out is deprecated, use --out-dir" in res.stderr
    res = CliRunner().invoke(app, ["demo", "--out-dir", str(tmp_path / "new")])
    assert res.exit_code == 0 and "DeprecationWarning" not in res.output
    assert got["out"] == tmp_path / "new" / "demo.nc"


@pytest.mark.parametrize("command", ["figures", "export-study"])
def test_old_out_of_study_folders_is_accepted(command: str, tmp_path: Path) -> None:
    res = CliRunner().invoke(app, [command, str(tmp_path / "none"), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "is not a directory" in res.output  # got past the flags
    assert "DeprecationWarning" in res.stderr


def test_export_study_needs_out_dir(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["export-study", str(tmp_path)])
    assert res.exit_code == 2 and "--out-dir" in res.output


# ------------------------------------------------------------------ rft calibrate --quiet
@pytest.mark.parametrize("quiet", [False, True])
def test_calibrate_quiet_keeps_only_failures(quiet: bool, tmp_path: Path, monkeypatch) -> None:
    import graindrag.rft.calibration

    class Stop(Exception):
        pass

    def fake_calibrate(folder: Path, scale: str, **kw: Any) -> None:
        kw["report"]("redoing plate-a.nc: incomplete or corrupt")
        kw["report"]("run plate-b.nc failed: boom")
        raise Stop

    monkeypatch.setattr(graindrag.rft.calibration, "calibrate", fake_calibrate)
    args = ["rft", "calibrate", "--out", str(tmp_path / "cal.nc"), "--scale", "smoke"]
    res = CliRunner().invoke(app, args + (["--quiet"] if quiet else []))
    assert isinstance(res.exception, Stop)
    assert "run plate-b.nc failed: boom" in res.stderr
    assert ("redoing plate-a.nc" in res.stderr) is not quiet


def test_note_printer(capsys) -> None:
    opts.note_printer(True)("dashboard: http://x")
    opts.note_printer(True)("settling failed: boom")
    opts.note_printer(False)("dashboard: http://y")
    err = capsys.readouterr().err
    assert "http://x" not in err and "settling failed: boom" in err and "http://y" in err
