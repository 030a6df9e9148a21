"""Mean and standard error of a correlated time series by block averaging.

Flyvbjerg & Petersen (J. Chem. Phys. 91, 461, 1989): average neighbouring pairs of samples
repeatedly ("blocking"); at level k there are n_k = n / 2^k blocks and the naive estimate
s_k^2 / n_k of the variance of the mean (s_k^2 the variance of the block means, divided by n_k)
rises with k until the blocks are longer than the correlation time, then stays on a plateau.

Choosing the plateau level (Jonsson, Phys. Rev. E 98, 043304, 2018, "automatic blocking"): at
level k let gamma_k be the lag-1 autocovariance of the block means and
``M_k = sum_{j >= k} n_j ((n_j - 1) s_j^2 / n_j^2 + gamma_j)^2 / s_j^4`` (the first term removes
the bias of the lag-1 estimate); for blocks that are already uncorrelated M_k is
chi-squared distributed with (levels - k) degrees of freedom. The chosen level is the first k
with M_k below that distribution's 99 % quantile. This uses every level's lag-1 correlation
instead of eyeballing a plateau, and it is robust where a "first level within the error bars of
the next" rule is fooled by the noise of the last few levels.

The test has little power once the blocks are only a few correlation times long, and it then
accepts block means that are still correlated (on AR(1) series with correlation time 10-50
samples it picks a level whose naive error is 20-40 % low). So the chosen level's naive variance
is multiplied by ``(1 + rho) / (1 - rho)``, with rho the (bias-corrected) lag-1 autocorrelation of
its block means clipped to [0, ``MAX_RESIDUAL_CORRELATION``]: the variance of the mean of a series
whose residual correlation decays geometrically, as every correlation does once blocks exceed the
correlation time. On AR(1) series (tests/rheology/test_statistics.py) this gives the exact
variance of the mean within about 25 % and 95 % intervals that hold 92-97 % of the time, for
series of more than ~20 correlation times. (A departure from both papers, stated here.)

Levels with fewer than ``MIN_BLOCKS`` blocks are not used, and a level with fewer than
``MIN_TESTED_BLOCKS`` cannot pass the test (its lag-1 estimate is too noisy). If none passes, the
series is too short for its correlation time: the result is the estimate of the last usable
level with ``converged = False`` (an underestimate, flagged, never silently accepted).
At each level an odd leading sample is dropped, so any length works.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# scipy.special, not scipy.stats: the protocol (imported in every LAMMPS rank) reaches this
# module, and scipy.stats costs seconds to import; chdtri(dof, 1 - q) is chi2.ppf(q, dof).
from scipy.special import chdtri

from granmix.core.errors import InputError

MIN_BLOCKS = 4
MIN_TESTED_BLOCKS = 16  # a level with fewer blocks cannot show its blocks are uncorrelated
CHI2_QUANTILE = 0.99
MAX_RESIDUAL_CORRELATION = 0.9


@dataclass(frozen=True)
class BlockAverage:
    """Result of :func:`block_average`.

    Attributes
    ----------
    mean : float
        Mean of the whole series.
    stderr : float
        Standard error of the mean at the chosen blocking level (NaN for fewer than 2 samples).
    level : int
        Chosen blocking level (blocks of 2^level samples).
    n_blocks : int
        Number of blocks at that level.
    converged : bool
        Whether the blocks of the chosen level passed the decorrelation test.
    residual_correlation : float
        Lag-1 autocorrelation of the chosen level's block means used in the correction.
    stderr_by_level : ndarray
        Naive standard error s_k / sqrt(n_k) at every usable level (the Flyvbjerg-Petersen curve).
    """

    mean: float
    stderr: float
    level: int
    n_blocks: int
    converged: bool
    stderr_by_level: np.ndarray
    residual_correlation: float = 0.0


def _levels(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per blocking level: block count n_k, variance s_k^2 (ddof 0) and lag-1 autocovariance."""
    counts, variances, gammas = [], [], []
    while len(x) >= MIN_BLOCKS:
        mean = x.mean()
        d = x - mean
        counts.append(len(x))
        variances.append(np.mean(d * d))
        gammas.append(np.sum(d[:-1] * d[1:]) / len(x))
        if len(x) % 2:
            x = x[1:]
        x = 0.5 * (x[0::2] + x[1::2])
    return np.array(counts), np.array(variances), np.array(gammas)


def block_average(series) -> BlockAverage:
    """Mean and standard error of the mean of a correlated 1D series (module docstring).

    Parameters
    ----------
    series : array_like (n,)
        Samples in time order (e.g. one bulk value per snapshot), finite.

    Returns
    -------
    BlockAverage
    """
    x = np.asarray(series, dtype=np.float64).ravel()
    if len(x) == 0:
        raise InputError("series", "[]", "at least one sample")
    if not np.all(np.isfinite(x)):
        raise InputError("series", "non-finite values", "finite samples")
    mean = float(x.mean())
    if len(x) < 2:
        return BlockAverage(mean, float("nan"), 0, len(x), False, np.zeros(0))
    if len(x) < MIN_BLOCKS:
        err = float(np.std(x, ddof=1) / np.sqrt(len(x)))
        return BlockAverage(mean, err, 0, len(x), False, np.array([err]))
    counts, variances, gammas = _levels(x)
    # unbiased variance of the mean at each level: s_k^2 / (n_k - 1)
    naive = np.sqrt(variances / (counts - 1))
    if np.all(variances == 0.0):  # a constant series has no error
        return BlockAverage(mean, 0.0, 0, int(counts[0]), True, naive)
    with np.errstate(invalid="ignore", divide="ignore"):
        bias = (counts - 1) * variances / counts**2
        terms = counts * np.where(variances > 0, (bias + gammas) / variances, 0.0) ** 2
    m_stat = np.cumsum(terms[::-1])[::-1]
    dof = len(counts) - np.arange(len(counts))
    passed = (m_stat < chdtri(dof, 1.0 - CHI2_QUANTILE)) & (counts >= MIN_TESTED_BLOCKS)
    if passed.any():
        level = int(np.argmax(passed))
        converged = True
    else:
        level = len(counts) - 1
        converged = False
    rho = float(np.clip((bias[level] + gammas[level]) / variances[level], 0.0,
                        MAX_RESIDUAL_CORRELATION)) if variances[level] > 0 else 0.0
    stderr = float(naive[level] * np.sqrt((1.0 + rho) / (1.0 - rho)))
    return BlockAverage(mean, stderr, level, int(counts[level]), converged, naive, rho)


def block_average_columns(series) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Block-average every column of a (n_samples, ...) array independently.

    Returns
    -------
    mean, stderr : ndarray (...)
    converged : bool ndarray (...)
        Columns containing non-finite samples give NaN mean and stderr and False.
    """
    a = np.asarray(series, dtype=np.float64)
    flat = a.reshape(a.shape[0], -1)
    mean = np.full(flat.shape[1], np.nan)
    err = np.full(flat.shape[1], np.nan)
    ok = np.zeros(flat.shape[1], bool)
    for k in range(flat.shape[1]):
        col = flat[:, k]
        if np.all(np.isfinite(col)):
            r = block_average(col)
            mean[k], err[k], ok[k] = r.mean, r.stderr, r.converged
    shape = a.shape[1:]
    return mean.reshape(shape), err.reshape(shape), ok.reshape(shape)


def effective_samples(series, stderr: float) -> float:
    """Uncorrelated samples' worth of a series whose mean has standard error ``stderr``:
    var(x) / stderr^2 [-] (n for white noise, n / g for a statistical inefficiency g). The
    block estimator is trustworthy from ~20 correlation times, about 10 of these (g ~ 2 tau);
    inf for a constant series, 0 where the error is not finite."""
    x = np.asarray(series, dtype=np.float64).ravel()
    if len(x) < 2 or not np.isfinite(stderr):
        return 0.0
    var = float(np.var(x, ddof=1))
    if stderr == 0.0:
        return math.inf if var == 0.0 else 0.0
    return var / stderr**2


def drift_z(series) -> float:
    """Significance of a linear drift over a correlated 1D series [-].

    ``z = b n / (sqrt(12) s)``, with b the least-squares slope per sample, n the length and s
    the standard error of the mean of the residuals about the line (:func:`block_average`).
    For a stationary series whose long-run variance is n s^2, the slope's variance is
    12 n s^2 / n^3 (n much longer than the correlation time), so z is a standard normal
    variable there; a transient still relaxing gives |z| >> 1. The residuals, not the series,
    give s: a drift inflates the blocking's error of the series itself (it reads as long
    correlation) and would hide behind it. 0 for fewer than 3 samples or a zero error."""
    x = np.asarray(series, dtype=np.float64).ravel()
    n = len(x)
    if n < 3:
        return 0.0
    t = np.arange(n) - 0.5 * (n - 1)
    slope = float(np.dot(t, x - x.mean()) / np.dot(t, t))
    s = block_average(x - x.mean() - slope * t).stderr
    if not s > 0:
        return 0.0
    return slope * n / (np.sqrt(12.0) * s)
