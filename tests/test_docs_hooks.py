"""The documentation's generated tables: complete, and the result-file table fails on drift."""

from __future__ import annotations

import importlib.util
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
        for name in field.annotation.model_fields:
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
