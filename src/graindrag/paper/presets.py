"""The paper's two designs as study presets: ``paper-speed`` and ``paper-depth``.

``paper-speed`` (Figs. 2-5, 8-10, 13-20): 16 speeds, 10.3 cm/s and 20.6 k cm/s for
k = 1..15, at D = 3.75, 7.5 and 15 cm; 31,276 grains in the 1 m box, a bed ~30 cm high.
``paper-depth`` (Figs. 6, 7, 11, 12, 21-25): 10 depths 3.75-37.5 cm at 61.8, 164.8 and
247.2 cm/s, i.e. 20.6 k cm/s for k = 3, 8, 12, which the captions round to 61.8 (61.7),
165 (168) and 247; 46,900 grains, ~45 cm high. Both: three shapes and five seeds, the paper's
travel of 270 d_small. The ``quick`` scale (:data:`QUICK`) keeps the grains, contact law and
intruder but cuts the box to 25 cm wide (grains scaled with the width, so the bed keeps the
paper's height and every depth fits), the travel, the grid and the seeds.

Importing this module registers both presets with :func:`graindrag.study.spec.register_preset`
(the study machinery imports :mod:`graindrag.paper` on its first preset lookup).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from ..study.spec import StudySpec, register_preset

__all__ = [
    "PAPER_DEPTHS",
    "PAPER_DEPTH_SPEEDS",
    "PAPER_SEEDS",
    "PAPER_SPEEDS",
    "PAPER_SPEED_DEPTHS",
    "PRESETS",
    "QUICK",
    "SHAPES3",
    "Scale",
    "paper_spec",
]

SHAPES3: tuple[str, ...] = ("circle", "half_circle", "inverted_half_circle")
#: The paper's 16 drag speeds (m/s): 10.3 cm/s and 20.6 k cm/s, k = 1..15 (Sec. II).
PAPER_SPEEDS: tuple[float, ...] = (0.103, *(round(0.206 * k, 6) for k in range(1, 16)))
#: Depths of the speed study (Figs. 3-5, 8-10, 17, 18, 20).
PAPER_SPEED_DEPTHS: tuple[float, ...] = (0.0375, 0.075, 0.15)
#: The 10 depths of the depth study, 3.75-37.5 cm (Sec. II).
PAPER_DEPTHS: tuple[float, ...] = tuple(round(0.0375 * k, 6) for k in range(1, 11))
#: Speeds of the depth study (Figs. 6, 7, 11, 12, 21-25): 20.6 k cm/s for k = 3, 8, 12.
PAPER_DEPTH_SPEEDS: tuple[float, ...] = (0.618, 1.648, 2.472)
PAPER_SEEDS: tuple[int, ...] = (0, 1, 2, 3, 4)


@dataclass(frozen=True)
class Scale:
    """How a preset is cut down: shared run parameters and the grid that remains."""

    params: dict[str, Any]
    speeds: tuple[float, ...]
    depths: tuple[float, ...]
    seeds: tuple[int, ...]


#: Box width of the quick scale (m): a quarter of the paper's 1 m.
QUICK_WIDTH = 0.25
#: Travel of the quick scale (m): 16 cm (~6 d_I, 53 d_small; the paper drags 270 d_small),
#: the first half (3.1 d_I) excluded from averages, ending 3.9 cm before the far wall.
QUICK_TRAVEL = 0.16

#: The quick scale of each preset (see the module docstring; timings in docs/reproduction.md).
QUICK: dict[str, Scale] = {
    "paper-speed": Scale(
        # 31,276 grains per metre of width keeps the paper's ~30 cm bed height
        params={"grains": round(31276 * QUICK_WIDTH), "width": QUICK_WIDTH, "travel": QUICK_TRAVEL},
        # 8 of the 16 speeds: those of Figs. 13-14 (10.3, 41.2, ..., 309 cm/s)
        speeds=(0.103, 0.412, 0.824, 1.236, 1.648, 2.266, 2.678, 3.09),
        depths=PAPER_SPEED_DEPTHS,
        seeds=(0, 1),
    ),
    "paper-depth": Scale(
        params={"grains": round(46900 * QUICK_WIDTH), "width": QUICK_WIDTH, "travel": QUICK_TRAVEL},
        speeds=PAPER_DEPTH_SPEEDS,
        depths=(0.0375, 0.075, 0.15, 0.225, 0.30, 0.375),
        seeds=(0, 1),
    ),
}

#: The paper's designs at full scale.
PRESETS: dict[str, dict[str, Any]] = {
    "paper-speed": {
        "shapes": list(SHAPES3),
        "speeds": list(PAPER_SPEEDS),
        "depths": list(PAPER_SPEED_DEPTHS),
        "seeds": list(PAPER_SEEDS),
        "params": {"grains": 31276},
    },
    "paper-depth": {
        "shapes": list(SHAPES3),
        "speeds": list(PAPER_DEPTH_SPEEDS),
        "depths": list(PAPER_DEPTHS),
        "seeds": list(PAPER_SEEDS),
        "params": {"grains": 46900},
    },
}


def paper_spec(name: str, scale: str = "full") -> StudySpec:
    """The paper's design ``name`` (a key of :data:`PRESETS`) at ``scale`` (full, quick)."""
    data = json.loads(json.dumps(PRESETS[name]))  # a deep copy
    if scale == "quick":
        q = QUICK[name]
        data.update(speeds=list(q.speeds), depths=list(q.depths), seeds=list(q.seeds))
        data["params"].update(q.params)
    suffix = "" if scale == "full" else f"-{scale}"
    return StudySpec(name=f"{name}{suffix}", preset=name, scale=scale, **data)


def _builder(name: str) -> Any:
    def build(scale: str) -> StudySpec:
        return paper_spec(name, scale)

    build.__doc__ = f"The {name} preset at a scale."
    return build


for _name in PRESETS:
    register_preset(_name, _builder(_name))
