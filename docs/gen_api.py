"""Generate the API reference (mkdocs-gen-files): one page per public name and module.

Public names are ``graindrag.__all__`` (each documented where it is defined, since the package
loads them lazily) and every module whose dotted path has no part starting with ``_``. The
module list is read from the source tree (importing a module compiles nothing: the kernels
compile on first call).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

SRC = Path(__file__).resolve().parent.parent / "src"
PACKAGE = SRC / "graindrag"


def top_level_names() -> dict[str, str]:
    """``graindrag.__all__`` -> the dotted path where each object is defined (the package
    may load them lazily, and mkdocstrings reads source, so it needs the defining module)."""
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))  # this tree's graindrag, installed or not
    import graindrag

    out = {}
    for name in graindrag.__all__:
        obj = getattr(graindrag, name)
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        defined = isinstance(module, str) and isinstance(qualname, str) and module != "graindrag"
        out[name] = f"{module}.{qualname}" if defined else f"graindrag.{name}"
    return out


def public_modules() -> list[str]:
    """Dotted names of graindrag's public modules and packages, sorted."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] == "__main__" or any(p.startswith("_") for p in parts):
            continue
        out.append(".".join(parts))
    return out


def main() -> None:
    index = [
        "# API reference",
        "",
        "Generated from the docstrings (mkdocstrings). Everything is SI inside; inputs that",
        "carry units go through `graindrag.units`.",
        "",
        "## Top level (`graindrag.__all__`)",
        "",
    ]
    for name, target in top_level_names().items():
        page = f"reference/graindrag.{name}.md"
        with mkdocs_gen_files.open(page, "w") as f:
            f.write(f"# graindrag.{name}\n\n")
            if target != f"graindrag.{name}":
                f.write(f"`graindrag.{name}` is `{target}`.\n\n")
            f.write(f"::: {target}\n    options:\n      show_root_heading: false\n")
        index.append(f"- [`graindrag.{name}`](graindrag.{name}.md)")
    index += ["", "## Modules", ""]
    for module in public_modules():
        page = f"reference/{module}.md"
        with mkdocs_gen_files.open(page, "w") as f:
            f.write(f"# {module}\n\n::: {module}\n    options:\n      show_root_heading: false\n")
        index.append(f"- [`{module}`]({module}.md)")
    with mkdocs_gen_files.open("reference/index.md", "w") as f:
        f.write("\n".join(index) + "\n")


main()
