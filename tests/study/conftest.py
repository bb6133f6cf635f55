"""Shared fixtures of the study tests: one 2-worker LocalCluster and a grid study."""

from __future__ import annotations

import pytest
from study_helpers import SHAPES, tiny_spec


@pytest.fixture(scope="session")
def client():
    """A LocalCluster of 2 single-threaded worker processes, shared by the study tests."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="session")
def grid_study(tmp_path_factory, client):
    """3 shapes x 2 speeds x 2 depths (1.5, 2 cm) x 2 seeds = 24 tiny runs, swept once."""
    from graindrag.study.sweep import sweep

    out = tmp_path_factory.mktemp("grid") / "tiny"
    summary = sweep(tiny_spec(shapes=SHAPES, depths=[0.015, 0.02]), out, client=client)
    assert summary.runs_done_now == 24 and not summary.failed
    return out
