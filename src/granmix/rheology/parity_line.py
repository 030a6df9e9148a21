"""The straight line of a parity plot (model against data) with its 95 % confidence band
(paper Figs. 2-5; docs/fits.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError
from granmix.rheology.fits import as_data, check_count, t_quantile


@dataclass(frozen=True)
class LinearFit:
    """Ordinary least-squares line y = slope x + intercept with its 95 % confidence band.

    The band is that of the mean line (paper Figs. 2-5, "95 % confidence interval for the linear
    fitting"): y_hat(x) +- t_{0.975, n-2} s sqrt(1/n + (x - x_mean)^2 / Sxx), with s^2 = SSR/(n-2).
    """

    slope: float
    intercept: float
    slope_ci95: tuple[float, float]
    intercept_ci95: tuple[float, float]
    r2: float
    s: float
    n: int
    x_mean: float
    sxx: float

    def __call__(self, x):
        return self.slope * np.asarray(x, dtype=float) + self.intercept

    def band(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) edges of the 95 % confidence band of the line at x."""
        x = np.asarray(x, dtype=float)
        half = t_quantile(self.n - 2) * self.s * np.sqrt(
            1.0 / self.n + (x - self.x_mean) ** 2 / self.sxx)
        y = self(x)
        return y - half, y + half

    def to_dict(self) -> dict[str, object]:
        return {"slope": {"value": self.slope, "ci95": list(self.slope_ci95)},
                "intercept": {"value": self.intercept, "ci95": list(self.intercept_ci95)},
                "r2": self.r2, "n": self.n}


def fit_line(x, y) -> LinearFit:
    """Fit y = slope x + intercept by ordinary least squares (x: data, y: model in a parity
    plot). Needs at least 3 points with distinct x."""
    x = as_data("x", x)
    y = as_data("y", y, x.size)
    check_count("line", x.size, 2)
    x_mean = float(x.mean())
    sxx = float(np.sum((x - x_mean) ** 2))
    if not sxx > 0:
        raise InputError("x", "all equal", "at least two distinct values")
    slope = float(np.sum((x - x_mean) * (y - y.mean())) / sxx)
    intercept = float(y.mean() - slope * x_mean)
    res = y - (slope * x + intercept)
    s = float(np.sqrt(np.sum(res**2) / (x.size - 2)))
    syy = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / syy if syy > 0 else 1.0
    t = t_quantile(x.size - 2)
    se_slope = s / np.sqrt(sxx)
    se_int = s * np.sqrt(1.0 / x.size + x_mean**2 / sxx)
    return LinearFit(slope, intercept, (slope - t * se_slope, slope + t * se_slope),
                     (intercept - t * se_int, intercept + t * se_int), r2, s, x.size, x_mean,
                     sxx)
