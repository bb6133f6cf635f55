"""Figures of the grid study (3 shapes x 2 speeds x 2 depths x 2 seeds): every figure is drawn,
with the number of series its caption implies for this grid, and the CLI writes them."""

from __future__ import annotations

import pytest
from matplotlib.collections import EllipseCollection
from matplotlib.container import ErrorbarContainer
from matplotlib.quiver import Quiver
from study_helpers import tiny_spec
from typer.testing import CliRunner

from graindrag.cli import app
from graindrag.paper.figures import FIGURES, draw_all, runs_read
from graindrag.study.combine import combine
from graindrag.study.seeds import average
from graindrag.study.sweep import sweep

pytest.importorskip("distributed")

# per figure, per axes: (error-bar series, fit lines, plain data lines); 2 speeds, 2 depths
EXPECTED: dict[str, list[tuple[int, int, int]]] = {
    "fig02": [(0, 0, 2), (0, 0, 2)],  # drag and lift vs travel, one line per speed
    "fig03": [(2, 1, 0)],
    "fig04": [(2, 1, 0)],
    "fig05": [(2, 1, 0)],  # depths + fit
    "fig06": [(2, 2, 0)],  # one speed each with its linear fit
    "fig07": [(4, 4, 0)],  # 2 shapes x 2 speeds, each fitted
    "fig08": [(2, 0, 0)],
    "fig09": [(2, 0, 0)],
    "fig10": [(2, 0, 0)],
    "fig11": [(2, 0, 0)],
    "fig12": [(4, 0, 0)],
    "fig13": [(0, 0, 2)],
    "fig14": [(0, 0, 2)],  # one profile per speed
    "fig17": [(4, 2, 0)],  # top/bottom x depths, quadratic fits top (shallow), bottom (deep)
    "fig18": [(4, 0, 0)],
    "fig20": [(4, 0, 0), (4, 0, 0)],  # (a) half-circle, (b) inverted
    "fig21": [(0, 0, 2)],
    "fig22": [(0, 0, 2), (0, 0, 2)],  # main + inset at another V
    "fig23": [(4, 0, 0)],
    "fig24": [(4, 0, 0)],
    "fig25": [(4, 0, 0), (4, 0, 0)],
}


def _counts(ax) -> tuple[int, int, int]:
    bars = sum(isinstance(c, ErrorbarContainer) for c in ax.containers)
    fits = sum(line.get_gid() == "fit" for line in ax.lines)
    series = sum(line.get_gid() == "series" for line in ax.lines)
    return bars, fits, series


@pytest.fixture(scope="module")
def study(grid_study):
    return grid_study


@pytest.fixture(scope="module")
def combined(study):
    return combine(study)


@pytest.mark.slow
def test_every_figure_with_its_series(study, combined) -> None:
    results = {r.name: r for r in draw_all(study, keep=True, data=combined)}
    assert list(results) == list(FIGURES) and len(FIGURES) == 24
    for name, res in results.items():
        assert res.skipped is None, f"{name}: {res.skipped}"
        assert [p.name for p in res.paths] == [f"{name}.png", f"{name}.pdf"]
        assert all(p.stat().st_size > 1000 for p in res.paths)
        axes = [
            a
            for ax in res.figure.axes
            if ax.get_label() != "<colorbar>"
            for a in (ax, *ax.child_axes)
        ]  # insets are child axes
        if name in EXPECTED:
            assert [_counts(ax) for ax in axes] == EXPECTED[name], name
    quiver = [c for c in results["fig15"].figure.axes[0].collections if isinstance(c, Quiver)]
    assert len(quiver) == 1
    for name, panels in (("fig16", 1), ("fig19", 2)):  # one snapshot per speed (2 here)
        snaps = [
            ax
            for ax in results[name].figure.axes
            if any(isinstance(c, EllipseCollection) for c in ax.collections)
        ]
        assert len(snaps) == panels, name


def test_missing_data_skips_with_a_reason(study, combined, client) -> None:
    res = {
        r.name: r
        for r in draw_all(
            study, only=["fig03", "fig13"], keep=True, out=study / "fig-subset", data=combined
        )
    }
    assert res["fig03"].notes and "3.75" in res["fig03"].notes[0]  # substitution reported
    tiny = study.parent / "one-depth"
    sweep(tiny_spec(), tiny, cache=study / "beds", client=client)
    one = {r.name: r for r in draw_all(tiny, only=["fig03", "fig04", "fig06", "fig22"])}
    assert "depth" in one["fig06"].skipped and "half_circle" in one["fig04"].skipped
    assert one["fig03"].skipped is None and one["fig22"].skipped is not None


@pytest.mark.slow
def test_figures_cli_against_froude(study, combined) -> None:
    res = CliRunner().invoke(app, ["figures", str(study), "--vs", "fr", "--only", "fig03,fig17"])
    assert res.exit_code == 0, res.output
    assert (study / "figures" / "fig03_fr.png").is_file()
    assert (study / "figures" / "fig17_fr.pdf").is_file()
    fig = draw_all(study, vs="fr", only=["fig03"], keep=True, data=combined)[0].figure
    assert fig.axes[0].get_xscale() == "log" and "Fr" in fig.axes[0].get_xlabel()
    bad = CliRunner().invoke(app, ["figures", str(study), "--only", "fig99"])
    assert bad.exit_code == 2 and "fig99" in bad.output


@pytest.mark.slow
def test_report_cli(study) -> None:
    res = CliRunner().invoke(app, ["report", str(study)])
    assert res.exit_code == 0, res.output
    assert "trail onset" in res.output and "a + b V^2" in res.output
    assert (study / "report" / "fit_drag_vs_depth.csv").is_file()


def test_a_record_keeps_the_runs_the_registered_pickers_name(
    study, combined, tmp_path, monkeypatch
) -> None:
    """The paper's single-run figures name the runs whose extracts a record keeps; another
    registered picker adds its own, and the record keeps no other run."""
    from graindrag.study import record as rec

    paper = runs_read(combined, average(combined))
    files = [str(p) for p in combined["run_file"].values.ravel() if p]
    assert paper and set(paper) < set(files)
    extra = next(p for p in files if p not in paper)
    monkeypatch.setattr(rec, "_RUN_PICKERS", list(rec._RUN_PICKERS))
    rec.register_run_picker(lambda ds, avg: [extra])
    result = rec.export_study(study, tmp_path / "record")
    averaged = tmp_path / "record" / rec.AVERAGED_NC
    kept = {p for p in files if rec.read_extract(averaged, p) is not None}
    assert kept == {*paper, extra}, result


def test_the_old_module_paths_hold_the_same_objects() -> None:
    """graindrag.study.analysis and .figures re-export what moved (kept for one release)."""
    from graindrag.paper import figures as paper_figures
    from graindrag.study import analysis, combine, features, fits, report, seeds
    from graindrag.study import figures as old_figures

    for module in (combine, seeds, fits, features, report):
        for name in module.__all__:
            assert getattr(analysis, name) is getattr(module, name), name
    assert set(analysis.__all__) <= set(dir(analysis))
    for name in paper_figures.__all__:
        assert getattr(old_figures, name) is getattr(paper_figures, name), name
    assert old_figures.FIGURES["fig13"].__module__ == "graindrag.paper.figures_speed"

