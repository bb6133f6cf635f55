"""The flat half list against brute force, its growth on overflow, and the wall candidates."""

from __future__ import annotations

import numpy as np
import pytest

from graindrag.kernels import engine
from graindrag.kernels.layout import G_R, G_X, G_Y, N_G
from graindrag.kernels.neighbors import rebuild_grain_list

SKIN = 3e-4


def _dense_rows(n: int, seed: int, width: float = 0.05) -> np.ndarray:
    """Per-grain rows of a dense random packing (overlaps allowed: only geometry matters)."""
    rng = np.random.default_rng(seed)
    gr = np.zeros((n, N_G))
    gr[:, G_R] = np.where(rng.random(n) < 0.5, 0.0015, 0.0017)
    side = np.sqrt(n) * 0.0032
    gr[:, G_X] = rng.uniform(0.0, min(width, side), n)
    gr[:, G_Y] = rng.uniform(0.0, side * side / min(width, side), n)
    return gr


def _brute_pairs(gr: np.ndarray, ids: np.ndarray) -> set[tuple[int, int]]:
    """Pairs of original ids within r_i + r_j + skin, by all-pairs distances."""
    d = np.hypot(gr[:, None, G_X] - gr[None, :, G_X], gr[:, None, G_Y] - gr[None, :, G_Y])
    cut = gr[:, None, G_R] + gr[None, :, G_R] + SKIN
    i, j = np.nonzero(np.triu(d < cut, k=1))
    return {(min(ids[a], ids[b]), max(ids[a], ids[b])) for a, b in zip(i, j, strict=True)}


@pytest.mark.parametrize("nchunk", [1, 2, 3])
@pytest.mark.parametrize("capacity", [1, 6])
def test_flat_list_is_the_brute_force_half_list(nchunk: int, capacity: int) -> None:
    n = 600
    gr = _dense_rows(n, seed=nchunk)
    ids = np.arange(n, dtype=np.int64)
    brute = _brute_pairs(gr, ids)
    ref = np.zeros((2, n))
    pairs = np.zeros((2, capacity * n), dtype=np.int32)  # capacity 1 forces a regrowth
    seg = np.zeros((nchunk, 2), dtype=np.int64)
    pairs = rebuild_grain_list(gr, ids, ref, n, float(gr[:, G_R].max()), SKIN, pairs, seg, nchunk)
    bounds = [(n * c) // nchunk for c in range(nchunk + 1)]
    found = []
    for c in range(nchunk):
        p0, p1 = seg[c]
        i, j = pairs[0, p0:p1], pairs[1, p0:p1]
        assert np.all(j > i)  # half list, each pair once
        assert np.all((i >= bounds[c]) & (i < bounds[c + 1]))  # a chunk owns its first members
        assert np.all(np.diff(i) >= 0)  # in order of i: contiguous per grain
        found += [(min(ids[a], ids[b]), max(ids[a], ids[b])) for a, b in zip(i, j, strict=True)]
    assert len(found) == len(set(found))
    assert set(found) == brute
    # the re-sort permuted the rows: ids still name the same grains
    assert np.array_equal(np.sort(ids), np.arange(n))
    np.testing.assert_array_equal(ref[0], gr[:, G_X])


def test_wall_candidates_hold_every_grain_near_a_wall() -> None:
    n = 400
    width = 0.05
    gr = _dense_rows(n, seed=7, width=width)
    cand = set(engine.wall_candidates(gr, n, width, SKIN).tolist())
    gap = np.minimum.reduce([gr[:, G_Y], gr[:, G_X], width - gr[:, G_X]]) - gr[:, G_R]
    assert cand == set(np.nonzero(gap < SKIN)[0].tolist())
    assert len(cand) > 20  # the test means something: many grains are near the walls
