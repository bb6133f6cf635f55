"""Helpers of the study tests (a module with a unique name: ``conftest`` is ambiguous when
several test folders have one).

Beds are tiny (400 grains in an 8 cm box, ~5 cm deep) and runs short (2 cm of travel), so a
run takes well under a second once its bed is settled; each study settles one bed per seed.
"""

from __future__ import annotations

from graindrag.study.spec import StudySpec

#: Shared run parameters of every tiny study.
TINY = {"grains": 400, "width": "8 cm", "travel": "2 cm"}
#: Command-line flags for the same tiny runs.
TINY_FLAGS = ["--grains", "400", "--width", "8 cm", "--travel", "2 cm"]
#: Shapes of the grid study.
SHAPES = ["circle", "half_circle", "inverted_half_circle"]


def tiny_spec(**grid) -> StudySpec:
    """A tiny study: circle, 0.5 and 1.5 m/s, D = 1.5 cm, seeds 0 and 1 unless overridden."""
    data = {
        "name": "tiny",
        "shapes": ["circle"],
        "speeds": [0.5, 1.5],
        "depths": [0.015],
        "seeds": [0, 1],
        "params": dict(TINY),
    }
    data.update(grid)
    return StudySpec(**data)
