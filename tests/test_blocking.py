"""Error bars of correlated series: exact small cases and statistics of iid / AR(1) data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from graindrag.analysis.blocking import BlockingWarning, block_mean_sem, flyvbjerg_petersen_sem


def ar1(rho: float, n: int, seeds: int | list[int], *, burn: int = 2000) -> np.ndarray:
    """Unit-innovation AR(1) series x_t = rho x_{t-1} + e_t, one row per seed, stationary."""
    seed_list = list(range(seeds)) if isinstance(seeds, int) else seeds
    rows = [np.random.default_rng(s).standard_normal(n + burn) for s in seed_list]
    return lfilter([1.0], [1.0, -rho], np.array(rows), axis=1)[:, burn:]


def ar1_exact_sem(rho: float, n: int) -> float:
    """Asymptotic sem of the mean of an AR(1) series: sqrt(var (1+rho)/(1-rho) / n)."""
    var = 1.0 / (1.0 - rho**2)
    return math.sqrt(var * (1.0 + rho) / (1.0 - rho) / n)


def test_block_mean_sem_exact_small_case() -> None:
    # 23 values, 4 blocks of 5: samples 20..22 dropped at the end; block means 2, 7, 12, 17.
    values = np.arange(23.0)
    mean, sem = block_mean_sem(values, blocks=4)
    expected_sem = np.std([2.0, 7.0, 12.0, 17.0], ddof=1) / 2.0
    # sums of small integers: exact up to a few ulps
    assert mean == pytest.approx(9.5, rel=1e-12)
    assert sem == pytest.approx(expected_sem, rel=1e-12)


def test_block_mean_sem_drops_remainder_at_the_end() -> None:
    base = np.random.default_rng(1).standard_normal(40)
    with_tail = np.concatenate([base, [1e6, -1e6, 1e6]])  # 43 values: 3 left over
    # the three trailing outliers must not enter: results identical to the bit
    assert block_mean_sem(with_tail, 10) == block_mean_sem(base, 10)


def test_block_mean_sem_reduces_blocks_for_short_series() -> None:
    values = np.arange(15.0)  # 10 <= 15 < 20: b = max(2, 15 // 2) = 7 blocks of 2
    mean, sem = block_mean_sem(values, blocks=10)
    means = values[:14].reshape(7, 2).mean(axis=1)
    # same arithmetic as the definition: agreement to rounding
    assert mean == pytest.approx(means.mean(), rel=1e-12)
    assert sem == pytest.approx(means.std(ddof=1) / math.sqrt(7), rel=1e-12)
    # 3 values, 2 blocks -> 2 blocks of one sample: sem = |x0 - x1| / 2
    mean, sem = block_mean_sem(np.array([1.0, 4.0, 100.0]), blocks=2)
    assert (mean, sem) == pytest.approx((2.5, 1.5), rel=1e-12)  # exact small numbers


def test_block_mean_sem_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="blocks=10"):
        block_mean_sem(np.ones(9), blocks=10)
    with pytest.raises(ValueError, match="blocks must be >= 2"):
        block_mean_sem(np.ones(9), blocks=1)
    with pytest.raises(ValueError, match="finite"):
        block_mean_sem(np.array([1.0, np.nan, 2.0, 3.0]), blocks=2)


def test_block_mean_sem_unbiased_for_iid_data() -> None:
    n, seeds = 1000, 400
    rng = np.random.default_rng(7)
    sems = np.array([block_mean_sem(rng.standard_normal(n), 10)[1] for _ in range(seeds)])
    # E[sem^2] = sigma^2 / n exactly (ddof=1); the mean of 400 chi2_9/9 variates has relative
    # std sqrt(2/9)/20 = 2.4%, so 10% is a 4-sigma bound
    assert np.mean(sems**2) == pytest.approx(1.0 / n, rel=0.10)


def test_block_mean_sem_matches_ar1_asymptotics() -> None:
    rho, n, seeds = 0.8, 2**15, 400
    x = ar1(rho, n, seeds)
    sems = np.array([block_mean_sem(row, 10)[1] for row in x])
    # blocks of 3276 samples >> tau_int = (1+rho)/(1-rho) = 9: bias O(tau/L) < 1%;
    # statistical spread of the mean of 400 sem^2 is 2.4%, so 10% is a 4-sigma bound
    assert np.mean(sems**2) == pytest.approx(ar1_exact_sem(rho, n) ** 2, rel=0.10)


def test_flyvbjerg_petersen_iid() -> None:
    n = 2**14
    steps = []
    for seed in range(10):
        x = np.random.default_rng(100 + seed).normal(3.0, 2.0, n)
        sem, k = flyvbjerg_petersen_sem(x)
        steps.append(k)
        # at plateau level k the estimate has relative std 1/sqrt(2 n_k) <= 3% for k <= 4,
        # so 15% is a 5-sigma bound
        assert sem == pytest.approx(2.0 / math.sqrt(n), rel=0.15)
    # uncorrelated data: the test accepts level 0 in ~99% of cases
    assert steps.count(0) >= 8


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_flyvbjerg_petersen_ar1(rho: float) -> None:
    n = 2**16
    x = ar1(rho, n, list(range(200, 210)))
    exact = ar1_exact_sem(rho, n)
    for row in x:
        sem, k = flyvbjerg_petersen_sem(row)
        # the plateau for rho <= 0.9 sits at block lengths 2^k <= 2^8, i.e. >= 256 blocks:
        # relative std <= 1/sqrt(512) = 4.4%, residual bias ~ tau/2^k < 10%; 20% bounds both
        assert sem == pytest.approx(exact, rel=0.20)
        # blocks must be longer than the correlation time before the test passes
        assert 2**k >= (1 + rho) / (1 - rho)


def test_flyvbjerg_petersen_short_correlated_series_warns() -> None:
    x = ar1(0.999, 64, [5])[0]  # tau ~ 2000 >> 64 samples: no trustworthy plateau
    with pytest.warns(BlockingWarning, match="too short"):
        sem, k = flyvbjerg_petersen_sem(x)
    assert 64 >> k < 32  # the warning is about a plateau with fewer than 32 blocks
    assert sem > 0.0
    with pytest.raises(ValueError, match="at least 4"):
        flyvbjerg_petersen_sem(np.ones(3))
