"""Flat names -> RunConfig in one place (graindrag.overrides, formerly graindrag.configure):
aliases, lists in --set, --diameter, one naming rule."""

from __future__ import annotations

import subprocess
import sys

import pytest
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.config import RunConfig
from graindrag.overrides import (
    ALIASES,
    RUN_FLAGS,
    InputError,
    build_config,
    config_from_overrides,
    default_output,
    parse_sets,
)
from graindrag.study.spec import RunPoint, run_name


def test_set_parses_lists_of_points_and_quantities() -> None:
    flat = parse_sets(
        [
            "intruder.shape=polygon",
            "intruder.vertices=[[0,0],[0.01,0],[0,0.01]]",
            'grains.diameters=["3 mm", "3.4 mm"]',
            "contact.mu_grain=0.2",
        ]
    )
    cfg = build_config(flat)
    assert cfg.intruder.vertices == [(0.0, 0.0), (0.01, 0.0), (0.0, 0.01)]
    assert cfg.grains.diameters == pytest.approx((0.003, 0.0034), rel=1e-12)
    assert cfg.contact.mu_grain == 0.2


def test_set_with_a_broken_list_names_the_key() -> None:
    with pytest.raises(InputError, match=r"--set intruder.vertices: cannot read"):
        parse_sets(["intruder.vertices=[[0,0],[0.01"])


def test_one_alias_table_for_cli_and_python() -> None:
    assert set(RUN_FLAGS) <= set(ALIASES)
    base = RunConfig()
    cfg = config_from_overrides(base, speed="50 cm/s", diameter="3 cm", seed=3, threads=None)
    assert (cfg.drag.speed, cfg.intruder.diameter, cfg.bed.seed) == (0.5, 0.03, 3)
    assert cfg.numerics.threads is None and cfg.contact == base.contact
    with pytest.raises(InputError, match="did you mean 'speed'"):
        config_from_overrides(sped=1.0)
    with pytest.raises(ValueError, match="drag.speed"):  # InputError is a ValueError
        config_from_overrides(speed="3 cm")


def test_run_name_and_default_output_are_one_rule() -> None:
    cfg = build_config({"shape": "ellipse", "speed": "61.8 cm/s", "depth": "7.5 cm", "seed": 2})
    point = RunPoint(shape="ellipse", speed=0.618, depth=0.075, seed=2)
    assert default_output(cfg).name == run_name(point) == "ellipse-V61.8-D7.5-s2.nc"
    assert default_output(cfg).parent.name == "graindrag-out"


def test_diameter_flag_reaches_the_config() -> None:
    # a diameter too large for the box: the run is refused before any work, naming the field
    res = CliRunner().invoke(app, ["run", "--diameter", "20 m"])
    assert res.exit_code == 2
    assert "intruder.diameter" in res.output
    res = CliRunner().invoke(app, ["run", "--diameter", "5 cm", "--width", "8 cm"])
    assert res.exit_code == 2
    assert "intruder.diameter=0.05 m" in res.output  # the geometry check saw the flag's value


def test_study_does_not_import_the_cli() -> None:
    code = (
        "import sys, graindrag.study.spec, graindrag.study.sweep, graindrag.study.cli; "
        "assert 'graindrag.cli' not in sys.modules, 'study imports graindrag.cli'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_a_study_takes_a_polygon_outline_from_flat_names() -> None:
    from graindrag.study.spec import StudySpec

    vertices = parse_sets(["intruder.vertices=[[-0.01,-0.01],[0.01,-0.01],[0,0.01]]"])
    spec = StudySpec(shapes=["polygon"], speeds=[0.5], depths=[0.05], params=vertices)
    (cfg,) = spec.check()
    assert cfg.intruder.shape == "polygon" and len(cfg.intruder.vertices) == 3
    assert cfg.intruder.vertices[1] == (0.01, -0.01)


def test_the_old_module_name_still_works_and_warns() -> None:
    """``graindrag.configure`` re-exports every name of ``graindrag.overrides`` for one
    release, with a DeprecationWarning."""
    import importlib

    import graindrag.overrides as overrides

    with pytest.warns(DeprecationWarning, match="renamed graindrag.overrides"):
        old = importlib.reload(importlib.import_module("graindrag.configure"))
    assert set(old.__all__) == set(overrides.__all__) | {"DEFAULT_OUTPUT_DIR"}
    for name in old.__all__:
        assert getattr(old, name) is getattr(overrides, name), name
