"""The documentation's generated tables: complete, and the result-file table fails on drift."""

from __future__ import annotations

import importlib.util
import typing
from pathlib import Path

import pytest

from graindrag.config import RunConfig

HOOKS = Path(__file__).resolve().parent.parent / "docs" / "hooks" / "graindrag_docs.py"


@pytest.fixture(scope="module")
def hooks():
    spec = importlib.util.spec_from_file_location("graindrag_docs_hooks", HOOKS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_config_table_has_every_option(hooks) -> None:
    text = hooks.config_tables()
    for section, field in RunConfig.model_fields.items():
        model = field.annotation
        if typing.get_origin(model) is list:  # [[body]]: a list of tables
            model = typing.get_args(model)[0]
            assert f"### `[[{section}]]`" in text
        for name in model.model_fields:
            assert f"| `{section}.{name}` |" in text
    assert "| `contact.kappa` | `104000` | N/m^1.5 | &gt; 0 |" in text  # default, unit, range


def test_cli_table_has_every_command(hooks) -> None:
    text = hooks.cli_tables()
    for command in ("run", "demo", "plot", "export", "movie", "sweep", "report", "figures"):
        assert f"### `graindrag {command}`" in text
    assert "| `--snapshot-every` |" in text and "| `--color` | force |" in text


def test_result_table_is_checked_against_a_real_file(hooks, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("GRAINDRAG_CACHE", str(tmp_path / "beds"))
    hooks._tiny_result.cache_clear()
    text = hooks.result_tables()
    assert "| `drag` | time | N |" in text
    assert "| `grain_spin` | snapshot, grain | rad s-1 |" in text
    described = dict(hooks.VARIABLES)
    monkeypatch.delitem(hooks.VARIABLES, "lift_top")
    with pytest.raises(RuntimeError, match=r"undescribed \['lift_top'\]"):
        hooks.result_tables()
    monkeypatch.setattr(hooks, "VARIABLES", {**described, "drag_coefficient": "gone"})
    with pytest.raises(RuntimeError, match=r"no longer written \['drag_coefficient'\]"):
        hooks.result_tables()
    hooks._tiny_result.cache_clear()


def test_optional_pages_enter_the_nav_only_when_present(hooks, tmp_path) -> None:
    (tmp_path / "timestep.md").write_text("# Time step\n")
    nav = [{"Home": "index.md"}, {"Time step": "timestep.md"}, {"RFT": "rft.md"},
           {"More": [{"Dynamics": "dynamics.md"}, {"Home again": "index.md"}]}]  # fmt: skip
    config = hooks.on_config({"docs_dir": str(tmp_path), "nav": nav})
    assert config["nav"] == [
        {"Home": "index.md"}, {"Time step": "timestep.md"}, {"More": [{"Home again": "index.md"}]}
    ]  # fmt: skip


CLAIMS = """
[[record]]
design = "speed"
path = "docs/reproduction/paper-speed-full"
runs = 735
seeds = [0, 1, 2, 3, 4]
cells = 147
cpu_core_hours = 32.5
averaged_nc_bytes = 9801208
runs_csv_bytes = 177606
files = 48
bytes = 17087213

[[seed_check]]
design = "speed"
series = "lift"
cells = 147
dof = 588
scatter_ratio = 1.04
cells_beyond = 1
tail = ["half circle 41.2 cm/s 7.5 cm (10.1)"]

[[claim]]
id = "speed-b"
design = "speed"
figures = "3-5"
claim = "The drag is quadratic."
paper = ""
ours = "n = 1.88 ± 0.05"
verdict = "partly"
reason = ""

[[claim]]
id = "speed-a"
design = "speed"
figures = "8, 99"
claim = "The lift is positive | always."
paper = "always positive"
ours = "positive at 51 of 51 points, a > b"
verdict = "reproduced"
reason = "every point"

[[claim.number]]
name = "n"
value = 51
digits = 0
unit = ""
how = "count"
"""


def test_claim_tables_are_rendered_from_the_claims_file(hooks, tmp_path) -> None:
    path = tmp_path / "claims.toml"
    path.write_text(CLAIMS, encoding="utf-8")
    text = hooks.claims_markdown("speed", path)
    rows = text.splitlines()
    assert rows[0] == (
        "| paper's fig. | claim | the paper's value | ours (five-seed record) | verdict |"
    )
    # our figure linked where the record has it, plain where not; cells escaped
    assert rows[3] == (
        "| [8](reproduction/paper-speed-full/fig08.png), 99 | The lift is positive \\| always. | "
        "always positive | positive at 51 of 51 points, a &gt; b | **reproduced**: every point |"
    )
    assert rows[2].startswith("| [3](reproduction/paper-speed-full/fig03.png)-[5](")
    assert rows[2].endswith("| The drag is quadratic. | - | n = 1.88 ± 0.05 | **partly** |")
    assert "*2 claims: 1 reproduced, 1 partly." in text
    # a page one folder down links one folder up
    assert "(../reproduction/paper-speed-full/fig08.png)" in hooks.claims_markdown(
        "speed", path, base="../"
    )
    records = hooks.claims_markdown("records", path)
    assert "| speed | 735 | 5 | 147 | 32.5 | 48 | 17.1 MB | 9.8 MB | 178 kB |" in records
    assert "| speed | lift | 147 | 588 | 1.04 | 1: half circle 41.2 cm/s 7.5 cm (10.1) |" in (
        hooks.claims_markdown("seeds", path)
    )
    with pytest.raises(ValueError, match="no such design"):
        hooks.claims_markdown("depth", path)


def test_claims_markers_are_replaced_in_the_page(hooks, tmp_path, monkeypatch) -> None:
    from types import SimpleNamespace

    path = tmp_path / "claims.toml"
    path.write_text(CLAIMS, encoding="utf-8")
    monkeypatch.setattr(hooks, "CLAIMS_FILE", path)
    page = SimpleNamespace(file=SimpleNamespace(src_uri="reproduction.md"))
    text = hooks.on_page_markdown("# R\n\n<!-- claims: speed -->\n\nafter\n", page=page)
    assert "<!-- claims" not in text and "| The drag is quadratic. |" in text
    assert text.startswith("# R\n\n| paper's fig. |") and text.endswith("\n\nafter\n")
    assert hooks.on_page_markdown("no markers", page=page) == "no markers"
