"""Studies: many drag runs on a grid, run on Dask, averaged over seeds, fitted and plotted.

* :mod:`graindrag.study.spec`: what a study is (grid or explicit runs, shared parameters,
  the paper's presets and their ``quick`` scale) and its TOML format.
* :mod:`graindrag.study.sweep`: executes a study on a Dask cluster, one result file per run,
  skipping what is already done.
* :mod:`graindrag.study.analysis`: one dataset for the whole study, seed averages, fits,
  the trail-onset speed, the report tables.
* :mod:`graindrag.study.figures`: the paper's Figs. 2-25 from a study directory.
* :mod:`graindrag.study.cli`: the ``graindrag sweep``, ``report`` and ``figures`` commands.

Heavy imports (Dask, matplotlib) happen inside the submodules, not here.
"""

from __future__ import annotations

__all__ = ["analysis", "cli", "figures", "spec", "sweep"]
