"""Mean and standard error of correlated time series (drag, lift, contacts vs time).

Successive force samples of a dragged intruder are correlated over many sampling intervals,
so ``std/sqrt(n)`` underestimates the error of their mean. Two estimators are provided:

* :func:`block_mean_sem`: a fixed number of contiguous blocks (the error bar stored in the
  result attrs ``drag_sem`` etc.); simple and robust once each block is much longer than the
  correlation time.
* :func:`flyvbjerg_petersen_sem`: the blocking transformation of Flyvbjerg & Petersen
  (J. Chem. Phys. 91, 461 (1989)) with the automated plateau criterion of Jonsson
  (Phys. Rev. E 98, 043304 (2018)); it finds the block length itself.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import chi2

__all__ = ["BlockingWarning", "block_mean_sem", "flyvbjerg_petersen_sem"]

#: Significance level of Jonsson's test that the blocked series is uncorrelated.
PLATEAU_ALPHA = 0.01
#: Fewer blocks than this at the plateau: the test has little power and the error bar itself
#: is uncertain by more than 1/sqrt(2*32) = 12%, so a warning is issued.
MIN_PLATEAU_BLOCKS = 32


class BlockingWarning(UserWarning):
    """The series is too short for the blocking estimate to reach a plateau."""


def _as_series(values: np.ndarray) -> np.ndarray:
    """Flatten to a finite 1-D float array, or raise: NaN would silently poison the mean."""
    x = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite (got NaN or inf)")
    return x


def block_mean_sem(values: np.ndarray, blocks: int = 10) -> tuple[float, float]:
    """Mean and standard error of ``values`` from ``blocks`` contiguous blocks of equal length.

    The series is cut into ``b`` blocks of ``L = n // b`` samples starting at the first
    sample; the ``n - b*L`` samples left over at the END are dropped (never the start, so the
    first sample used is always the first one after the transient). The mean is the mean of
    the block means (i.e. of the ``b*L`` samples used) and
    ``sem = std(block means, ddof=1) / sqrt(b)``.

    Number of blocks (one rule): ``n < blocks`` raises ``ValueError``; ``n >= 2*blocks`` uses
    ``b = blocks``; in between (``blocks <= n < 2*blocks``) ``b = max(2, n // 2)``, so that
    blocks hold two samples each where the series allows it.
    """
    blocks = int(blocks)
    if blocks < 2:
        raise ValueError(f"blocks must be >= 2 to estimate a standard error, got {blocks}")
    x = _as_series(values)
    n = x.size
    if n < blocks:
        raise ValueError(f"need at least blocks={blocks} values, got {n}")
    b = blocks if n >= 2 * blocks else max(2, n // 2)
    length = n // b
    means = x[: b * length].reshape(b, length).mean(axis=1)
    return float(means.mean()), float(means.std(ddof=1) / np.sqrt(b))


def flyvbjerg_petersen_sem(values: np.ndarray) -> tuple[float, int]:
    """Standard error of the mean by the blocking transformation, and the steps it took.

    Level 0 is the series itself; level ``k+1`` averages neighbouring pairs of level ``k``
    (an odd last sample is dropped). At each level the error estimate is
    ``sqrt(var(x_k, ddof=1) / n_k)``; it grows with ``k`` and plateaus once blocks of
    ``2**k`` samples are uncorrelated. The plateau is the first level ``k`` whose statistic
    ``M_k = sum_{j>=k} n_j (gamma_j / s_j)**2`` (``gamma_j`` the lag-1 autocovariance,
    ``s_j`` the variance) lies below the 99% quantile of ``chi2(levels - k)`` (Jonsson 2018),
    i.e. no remaining level shows significant lag-1 correlation.

    The test has a false-alarm rate of about 1% per series, which moves the plateau to a
    deeper (noisier, still unbiased) level. Returns ``(sem, k)``. A :class:`BlockingWarning`
    says the series is too short when the plateau holds fewer than ``MIN_PLATEAU_BLOCKS``
    blocks (the last level is used if no level passes). Needs at least 4 values.
    """
    x = _as_series(values)
    if x.size < 4:
        raise ValueError(f"need at least 4 values for blocking, got {x.size}")
    sizes: list[int] = []
    sems: list[float] = []
    stats: list[float] = []
    while x.size >= 2:
        n = x.size
        sizes.append(n)
        d = x - x.mean()
        s = float(np.mean(d * d))
        gamma = float(np.sum(d[:-1] * d[1:]) / n)
        sems.append(float(np.sqrt(s / (n - 1))))  # = sqrt(var(ddof=1) / n)
        # a constant level carries no correlation information: count it as uncorrelated
        stats.append(n * (gamma / s) ** 2 if s > 0.0 else 0.0)
        m = (n // 2) * 2
        x = 0.5 * (x[0:m:2] + x[1:m:2])
    levels = len(sems)
    tail = np.cumsum(stats[::-1])[::-1]  # tail[k] = M_k
    passed = [k for k in range(levels) if tail[k] < chi2.ppf(1.0 - PLATEAU_ALPHA, levels - k)]
    k = passed[0] if passed else levels - 1
    blocks = sizes[k]
    if blocks < MIN_PLATEAU_BLOCKS:
        warnings.warn(
            f"blocking plateau at {blocks} blocks of {2**k} samples (< {MIN_PLATEAU_BLOCKS}): "
            "the series is too short for its correlation time; the error bar is unreliable",
            BlockingWarning,
            stacklevel=2,
        )
    return sems[k], k
