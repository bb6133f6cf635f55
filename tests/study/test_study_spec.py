"""Study specs: the paper's presets, their quick scale, the TOML format, the CLI lists."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from graindrag.overrides import InputError, default_output
from graindrag.study import spec as sp
from graindrag.study.spec import (
    SpecError,
    StudySpec,
    build_spec,
    parse_list,
    parse_seeds,
    preset_spec,
    run_name,
)

SHAPES = ["circle", "half_circle", "inverted_half_circle"]
#: Densest packing of the bidisperse disks (random close packing ~0.84 in 2D): an upper bound
#: on the area fraction, so grains * mean area / (width * PHI_MAX) bounds the bed height below.
PHI_MAX = 0.86


def test_paper_speed_preset_is_the_papers_design() -> None:
    spec = preset_spec("paper-speed")
    speeds_cm = [100 * v for v in spec.speeds]
    assert len(speeds_cm) == 16
    assert speeds_cm[0] == pytest.approx(10.3, abs=1e-9)
    assert speeds_cm[1:] == pytest.approx([20.6 * k for k in range(1, 16)], abs=1e-9)
    assert [100 * d for d in spec.depths] == pytest.approx([3.75, 7.5, 15.0])
    assert spec.shapes == SHAPES and spec.seeds == [0, 1, 2, 3, 4]
    assert spec.params["grains"] == 31276
    assert len(spec.points()) == 16 * 3 * 3 * 5
    cfg = spec.config(spec.points()[0])
    assert cfg.container.width == 1.0 and cfg.numerics.threads == 1
    assert cfg.resolved_travel() == pytest.approx(270 * 0.003)  # the paper's 270 d_small


def test_paper_depth_preset_is_the_papers_design() -> None:
    spec = preset_spec("paper-depth")
    assert [100 * d for d in spec.depths] == pytest.approx([3.75 * k for k in range(1, 11)])
    # Figs. 6, 7, 11, 12, 21-25: 61.8 (61.7), 165 (168) and 247 cm/s = 20.6 k, k = 3, 8, 12
    assert [100 * v for v in spec.speeds] == pytest.approx([61.8, 164.8, 247.2])
    assert spec.params["grains"] == 46900 and spec.seeds == [0, 1, 2, 3, 4]
    assert len(spec.points()) == 10 * 3 * 3 * 5


@pytest.mark.parametrize("name", ["paper-speed", "paper-depth"])
def test_quick_scale_keeps_the_physics_and_fits_every_depth(name) -> None:
    full, quick = preset_spec(name), preset_spec(name, "quick")
    f_cfg = full.config(full.points()[0])
    configs = quick.check()
    q = configs[0]
    for section in ("grains", "contact", "intruder", "numerics"):
        assert getattr(q, section) == getattr(f_cfg, section), section
    assert q.bed.model_dump(exclude={"grains"}) == f_cfg.bed.model_dump(exclude={"grains"})
    # grains scale with the width: the same bed height, so the same depths fit
    assert q.bed.grains / q.container.width == pytest.approx(
        f_cfg.bed.grains / f_cfg.container.width, rel=1e-3
    )
    g = q.grains
    area = 0.5 * math.pi * (g.diameters[0] ** 2 + g.diameters[1] ** 2) / 4
    height_min = q.bed.grains * area / (q.container.width * PHI_MAX)
    floor_gap = 2 * max(g.diameters)
    assert max(quick.depths) + 0.5 * q.intruder.diameter + floor_gap < height_min
    assert set(quick.speeds) <= set(full.speeds) and set(quick.depths) <= set(full.depths)
    assert len(quick.seeds) >= 2  # an error bar over independent beds


def test_run_name_is_the_default_name_of_graindrag_run() -> None:
    spec = preset_spec("paper-speed")
    for p in spec.points()[:40]:
        assert run_name(p) == default_output(spec.config(p)).name
    assert run_name(spec.points()[3]) == "circle-V61.8-D3.75-s0.nc"


EXAMPLE = """
name = "scan"
shapes = ["circle", "half_circle"]
speeds = ["10.3 cm/s", "1.03 m/s"]
depths = ["3.75 cm"]
seeds = 3

[run]
grains = 400
width = "8 cm"
travel = "2 cm"
"contact.mu_intruder" = 0.3

[run.measure]
snapshots = 2

[[runs]]
shape = "inverted_half_circle"
speed = "2 m/s"
depth = "1.5 cm"
seed = 7
"""


def test_study_toml_grid_params_and_explicit_runs(tmp_path) -> None:
    path = tmp_path / "scan.toml"
    path.write_text(EXAMPLE)
    spec = build_spec(study_file=path)
    assert spec.name == "scan" and spec.seeds == [0, 1, 2]
    assert spec.speeds == pytest.approx([0.103, 1.03]) and spec.depths == pytest.approx([0.0375])
    points = spec.points()
    assert len(points) == 2 * 2 * 1 * 3 + 1
    assert points[-1].shape == "inverted_half_circle" and points[-1].seed == 7
    cfg = spec.config(points[-1])
    assert cfg.contact.mu_intruder == 0.3 and cfg.measure.snapshots == 2
    assert cfg.container.width == pytest.approx(0.08) and cfg.drag.speed == 2.0
    # command-line values replace the file's
    spec2 = build_spec(study_file=path, grid={"seeds": [4]}, params={"grains": 500})
    assert spec2.seeds == [4] and spec2.config(spec2.points()[0]).bed.grains == 500


def test_study_toml_errors(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('sped = ["1 m/s"]\n')
    with pytest.raises(SpecError, match="did you mean 'speeds'"):
        build_spec(study_file=path)
    path.write_text('speeds = ["3 cm"]\ndepths = ["1 cm"]\n')
    with pytest.raises(SpecError, match="speeds"):
        build_spec(study_file=path)
    path.write_text('speeds = ["1 m/s"]\ndepths = ["1 cm"]\n[run]\ngrans = 4\n')
    with pytest.raises(InputError, match="grains"):
        build_spec(study_file=path).check()
    with pytest.raises(SpecError, match="applies to a preset"):
        build_spec(scale="quick", grid={"speeds": ["1 m/s"], "depths": ["1 cm"]})
    with pytest.raises(SpecError, match="no runs"):
        StudySpec(speeds=[1.0]).check()


def test_runs_sharing_a_file_name_are_refused() -> None:
    with pytest.raises(ValueError, match="file name"):
        StudySpec(speeds=[1.0, 1.0000000001], depths=[0.01])


def test_cli_lists() -> None:
    assert parse_list(" 10.3 cm/s, 1 m/s ") == ["10.3 cm/s", "1 m/s"]
    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    assert parse_seeds("5") == [5]
    with pytest.raises(SpecError):
        parse_seeds("3-1")
    with pytest.raises(SpecError):
        parse_list("1,,2")


def test_estimated_cost_counts_particle_steps() -> None:
    spec = StudySpec(
        speeds=[0.5], depths=[0.015], params={"grains": 400, "width": 0.08, "travel": 0.02}
    )
    cfg = spec.config(spec.points()[0])
    from graindrag.experiment import drag_dt

    assert sp.estimated_cost(cfg) == 400 * math.ceil(0.02 / (0.5 * drag_dt(cfg)))


def test_docstring_example_parses(tmp_path) -> None:
    doc = sp.__doc__
    start = doc.index("    name = ")
    block = doc[start : doc.index("Keys given on the command line")]
    text = "\n".join(line[4:] for line in block.splitlines())
    path = Path(tmp_path) / "doc.toml"
    path.write_text(text)
    spec = build_spec(study_file=path)
    assert spec.preset == "paper-speed" and spec.scale == "quick"
    assert len(spec.points()) == 3 * 3 * 2 * 5 + 1


def test_sweeps_on_one_directory_record_the_union_of_their_grids(tmp_path) -> None:
    from graindrag.study.sweep import read_spec, write_spec

    base = {"name": "s", "depths": [0.02, 0.01], "params": {"grains": 300}}
    write_spec(StudySpec(shapes=["half_circle"], speeds=[0.618, 2.472], **base), tmp_path)
    write_spec(StudySpec(shapes=["circle"], speeds=[0.618 * (1 + 1e-9)], **base), tmp_path)
    both = read_spec(tmp_path)
    assert both.shapes == ["half_circle", "circle"]
    assert both.speeds == [0.618, 2.472]  # 6 significant digits name one run: not repeated
    assert both.depths == [0.01, 0.02]
    assert len(both.grid().points()) == 2 * 2 * 2  # the axes' product ...
    # ... of which the study runs only the cells a sweep asked for: 2 x 2 + 1 x 2
    assert [(g.shapes, len(g.points())) for g in both.sweeps] == [
        (["half_circle"], 4),
        (["circle"], 2),
    ]
    assert len(both.points()) == 2 * 2 + 2
    assert {p.shape for p in both.points() if p.speed > 1.0} == {"half_circle"}
    # a study of other shared parameters is another study: it replaces the record
    write_spec(StudySpec(shapes=["circle"], speeds=[1.0], depths=[0.01], name="s"), tmp_path)
    assert (read_spec(tmp_path).speeds, read_spec(tmp_path).params) == ([1.0], {})


def test_explicit_runs_add_nothing_to_the_grid_axes(tmp_path) -> None:
    from graindrag.study.sweep import read_spec, write_spec

    run = sp.RunPoint(shape="half_circle", speed=0.5, depth=0.01, seed=3)
    write_spec(StudySpec(name="s", speeds=[], depths=[], runs=[run]), tmp_path)
    write_spec(StudySpec(name="s", speeds=[1.0], depths=[0.02]), tmp_path)
    both = read_spec(tmp_path)
    assert (both.shapes, both.speeds, both.depths, both.seeds) == (["circle"], [1.0], [0.02], [0])
    assert both.runs == [run] and len(both.points()) == 2


def test_a_recorded_study_resumes_its_cells_and_grows_by_a_new_grid(tmp_path) -> None:
    from graindrag.study.sweep import read_spec, write_spec

    base = {"name": "s", "depths": [0.01], "params": {"grains": 300}}
    write_spec(StudySpec(shapes=["half_circle"], speeds=[0.5, 1.0], **base), tmp_path)
    write_spec(StudySpec(shapes=["circle"], speeds=[2.0], **base), tmp_path)
    recorded = read_spec(tmp_path)
    assert len(recorded.grid().points()) == 6 and len(recorded.points()) == 3
    # --out DIR alone: exactly the cells asked for, and the record does not change
    resumed = build_spec(base=recorded, params={"grains": None})
    assert resumed.points() == recorded.points()
    before = (tmp_path / "study.json").read_text()
    write_spec(resumed, tmp_path)
    assert (tmp_path / "study.json").read_text() == before
    # a sweep asking again for cells already asked adds no grid
    write_spec(StudySpec(shapes=["circle"], speeds=[2.0], **base), tmp_path)
    assert len(read_spec(tmp_path).sweeps) == 2
    # --out DIR --speeds ...: the recorded axes with the new speeds, one more grid
    grown = build_spec(base=recorded, grid={"speeds": ["3 m/s"]})
    assert grown.sweeps == [] and len(grown.points()) == 2
    write_spec(grown, tmp_path)
    assert len(read_spec(tmp_path).points()) == 3 + 2


def test_a_study_json_without_sweeps_reads_as_its_grid(tmp_path) -> None:
    """A record written before ``sweeps`` existed: its axes' product, as it was read then."""
    from graindrag.study.sweep import SPEC_FILE, read_spec, write_spec

    old = StudySpec(name="s", shapes=["circle", "half_circle"], speeds=[0.5, 1.0], depths=[0.01])
    data = old.model_dump(mode="json")
    del data["sweeps"]
    (tmp_path / SPEC_FILE).write_text(json.dumps(data, indent=2))
    spec = read_spec(tmp_path)
    assert spec.sweeps == [] and len(spec.points()) == 4
    # the next sweep of the same study keeps the old grid as the first one asked for
    write_spec(StudySpec(name="s", shapes=["circle"], speeds=[2.0], depths=[0.01]), tmp_path)
    both = read_spec(tmp_path)
    assert [len(g.points()) for g in both.sweeps] == [4, 1] and len(both.points()) == 5


def test_presets_come_from_a_registry(monkeypatch) -> None:
    """A package registers its presets; the paper's are registered by graindrag.paper, and
    the names this module held before it are still importable."""
    monkeypatch.setattr(sp, "_PRESETS", dict(sp._PRESETS))
    assert sp.preset_names()[:2] == ["paper-speed", "paper-depth"]

    def tiny(scale: str) -> StudySpec:
        speeds = [0.5] if scale == "quick" else [0.5, 1.0]
        return StudySpec(name=f"tiny-{scale}", preset="tiny", scale=scale, speeds=speeds,
                         depths=[0.01], params={"grains": 300})  # fmt: skip

    sp.register_preset("tiny", tiny)
    assert "tiny" in sp.preset_names()
    spec = build_spec(preset="tiny", scale="quick", params={"width": "9 cm"})
    assert (spec.name, spec.speeds, spec.params) == ("tiny-quick", [0.5], {"grains": 300,
                                                                          "width": "9 cm"})
    with pytest.raises(SpecError, match="did you mean 'tiny'"):
        preset_spec("tinny")
    with pytest.raises(SpecError, match="unknown scale"):
        preset_spec("tiny", "huge")
    from graindrag.paper import presets
    from graindrag.study.spec import PAPER_SPEEDS, PRESETS, QUICK, SHAPES3

    assert (PRESETS, QUICK, SHAPES3) == (presets.PRESETS, presets.QUICK, presets.SHAPES3)
    assert len(PAPER_SPEEDS) == 16
    with pytest.raises(AttributeError):
        sp.NOT_A_NAME  # noqa: B018
