"""Studies: many drag runs on a grid, run on Dask, averaged over seeds, fitted and reported.

* :mod:`graindrag.study.spec`: what a study is (grid or explicit runs, shared parameters),
  its TOML format, and the preset registry (:func:`~.spec.register_preset`).
* :mod:`graindrag.study.directory`: a study directory's layout and ``study.json``, the study
  it records with the cells each sweep asked for.
* :mod:`graindrag.study.runs`: each planned run's state (done, partial, missing), the work
  done and left, the order runs start in.
* :mod:`graindrag.study.sweep`: executes a study on a Dask cluster (or batched on a GPU), one
  result file per run, skipping what is already done.
* :mod:`graindrag.study.combine`: every run file of a study as one dataset.
* :mod:`graindrag.study.seeds`: seed averages and the seed-scatter check.
* :mod:`graindrag.study.fits`: weighted fits of the averaged curves, with uncertainties.
* :mod:`graindrag.study.features`: curve extrema, sign changes, the trail-onset speeds.
* :mod:`graindrag.study.report`: the report tables and the cost.
* :mod:`graindrag.study.record`: the compact record a reproduction commits.
* :mod:`graindrag.study.cli`: the ``graindrag sweep``, ``report``, ``figures`` and
  ``export-study`` commands.

The paper's presets and figures live in :mod:`graindrag.paper`, which registers them here.
:mod:`graindrag.study.analysis` and :mod:`graindrag.study.figures` are deprecated aliases,
kept importable for one release. Heavy imports (Dask, matplotlib) happen inside the
submodules, not here.
"""

from __future__ import annotations

__all__ = [
    "analysis",
    "cli",
    "combine",
    "directory",
    "features",
    "figures",
    "fits",
    "record",
    "report",
    "runs",
    "seeds",
    "spec",
    "sweep",
]
