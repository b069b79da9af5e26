"""Least-squares line fits for the rig data: lines, lines through the origin, the
clipped current line of an amplifier, and the Student t quantiles behind their 95 %
intervals. Pure numpy; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Student t quantiles (two-sided 95 %) for 1..10 degrees of freedom; beyond, the
# Cornish-Fisher expansion is accurate to 1e-3.
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228)


def t975(dof: int) -> float:
    if dof < 1:
        return math.nan
    if dof <= len(_T975):
        return _T975[dof - 1]
    z = 1.959964
    return z + (z ** 3 + z) / (4 * dof) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * dof ** 2)


def ci95(se: float, dof: int) -> float:
    """95 % half-width of an estimate with standard error ``se`` on ``dof`` degrees of freedom."""
    return t975(dof) * se if dof > 0 and math.isfinite(se) else math.nan


@dataclass(frozen=True)
class Estimate:
    value: float
    se: float  # standard error; NaN when unknown
    dof: int   # degrees of freedom behind se

    @property
    def ci95(self) -> float:
        return ci95(self.se, self.dof)


@dataclass(frozen=True)
class LineFit:
    """y = intercept + slope x by (weighted) least squares, with the parameter covariance."""

    intercept: float
    slope: float
    cov: np.ndarray  # 2x2 of (intercept, slope); NaN without residual degrees of freedom
    n: int
    r2: float
    rms: float       # unweighted residual RMS

    @property
    def dof(self) -> int:
        return self.n - 2

    @property
    def root(self) -> float:
        """x where the line crosses y = 0."""
        return -self.intercept / self.slope

    @property
    def root_se(self) -> float:
        j = np.array([-1.0 / self.slope, self.intercept / self.slope ** 2])
        return float(math.sqrt(max(j @ self.cov @ j, 0.0))) if self.dof > 0 else math.nan

    @property
    def slope_se(self) -> float:
        return float(math.sqrt(self.cov[1, 1])) if self.dof > 0 else math.nan


def fit_line(x: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None) -> LineFit:
    x, y = np.asarray(x, float), np.asarray(y, float)
    wt = np.ones_like(x) if weights is None else np.asarray(weights, float)
    sw = np.sqrt(wt)
    a = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)
    resid = y - a @ coef
    n = len(x)
    normal = (a * wt[:, None]).T @ a
    if n > 2 and np.linalg.cond(normal) < 1e12:
        sigma2 = float(wt @ resid ** 2) / (n - 2)
        cov = sigma2 * np.linalg.inv(normal)
    else:
        cov = np.full((2, 2), math.nan)
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / sst if sst > 0 else math.nan
    return LineFit(float(coef[0]), float(coef[1]), cov, n, r2,
                   float(math.sqrt(np.mean(resid ** 2))))


@dataclass(frozen=True)
class ProportionalFit:
    """y = k x through the origin (thrust against w|w|)."""

    k: float
    se: float
    n: int
    r2: float
    rms: float
    max_abs_residual: float


def fit_proportional(x: np.ndarray, y: np.ndarray) -> ProportionalFit:
    x, y = np.asarray(x, float), np.asarray(y, float)
    sxx = float(x @ x)
    k = float(x @ y) / sxx
    resid = y - k * x
    n = len(x)
    se = math.sqrt(float(resid @ resid) / (n - 1) / sxx) if n > 1 else math.nan
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / sst if n > 1 and sst > 0 else math.nan
    return ProportionalFit(k, se, n, r2, float(math.sqrt(np.mean(resid ** 2))),
                           float(np.max(np.abs(resid))))


# --------------------------------------------------------------------------- amplifier


@dataclass(frozen=True)
class AmplifierFit:
    """i = G (v + b) in the linear range; points at the current limit detected."""

    line: LineFit                # current against voltage, limit points left out
    on_limit: np.ndarray         # bool per point (file order)
    forward_plateau: np.ndarray  # currents of the points on the positive limit
    reverse_plateau: np.ndarray

    @property
    def gain(self) -> float:
        return self.line.slope

    @property
    def gain_se(self) -> float:
        return self.line.slope_se

    @property
    def bias(self) -> float:
        return self.line.intercept / self.line.slope

    def limit_voltage(self, current_limit: float, sign: int) -> float:
        """Input voltage where the current reaches +-current_limit."""
        return sign * current_limit / self.gain - self.bias


# A level must be flat: its points' slope at most this fraction of the line's. A curved
# current (an open-loop ESC's rises faster and faster) is better fitted by a clipped line
# than a straight one too, but its "plateau" climbs as steeply as the line: no limit.
PLATEAU_FLATNESS = 0.25


def fit_amplifier(voltage: np.ndarray, current: np.ndarray) -> AmplifierFit:
    """Clipped-line fit of the current: choose how many points at each end of the sweep
    sit on a level (the current limit) by the Bayesian information criterion; a level
    needs two points, so one point exactly at the corner stays on the line, and it must be
    flat (PLATEAU_FLATNESS), or that end has no limit."""
    order = np.argsort(voltage, kind='stable')
    v, i = voltage[order], current[order]
    n = len(v)

    def cost(k_lo: int, k_hi: int) -> float:
        mid = slice(k_lo, n - k_hi)
        line = fit_line(v[mid], i[mid])
        sse = float(np.sum((i[mid] - line.intercept - line.slope * v[mid]) ** 2))
        for part in (i[:k_lo], i[n - k_hi:]):
            if len(part):
                sse += float(np.sum((part - part.mean()) ** 2))
        params = 2 + (k_lo > 0) + (k_hi > 0)
        return n * math.log(max(sse, 1e-12 * n) / n) + params * math.log(n)

    candidates = [0] + list(range(2, n - 2))
    k_lo = k_hi = 0
    for _ in range(6):  # alternate the two ends until neither moves
        new_hi = min((c for c in candidates if n - k_lo - c >= 3), key=lambda c: cost(k_lo, c))
        new_lo = min((c for c in candidates if n - new_hi - c >= 3),
                     key=lambda c: cost(c, new_hi))
        if (new_lo, new_hi) == (k_lo, k_hi):
            break
        k_lo, k_hi = new_lo, new_hi
    if k_lo or k_hi:
        slope = fit_line(v[k_lo:n - k_hi], i[k_lo:n - k_hi]).slope
        k_lo = k_lo if _flat(v[:k_lo], i[:k_lo], slope) else 0
        k_hi = k_hi if _flat(v[n - k_hi:], i[n - k_hi:], slope) else 0
    limited_sorted = np.zeros(n, bool)
    limited_sorted[:k_lo] = True
    limited_sorted[n - k_hi:] = True
    on_limit = np.zeros(n, bool)
    on_limit[order] = limited_sorted
    line = fit_line(v[k_lo:n - k_hi], i[k_lo:n - k_hi])
    return AmplifierFit(line, on_limit, i[n - k_hi:], i[:k_lo])


def _flat(v: np.ndarray, i: np.ndarray, line_slope: float) -> bool:
    if len(v) < 2 or np.ptp(v) == 0.0:
        return True
    return abs(fit_line(v, i).slope) <= PLATEAU_FLATNESS * abs(line_slope)


@dataclass(frozen=True)
class ErrorFigures:
    """Thrust errors of a model on some data: N and % of the data's max thrust."""

    max_n: float
    rms_n: float
    max_thrust_n: float
    points: int

    @property
    def max_percent(self) -> float:
        return 100.0 * self.max_n / self.max_thrust_n

    @property
    def rms_percent(self) -> float:
        return 100.0 * self.rms_n / self.max_thrust_n

    def to_dict(self) -> dict:
        return {'max_N': self.max_n, 'rms_N': self.rms_n, 'max_percent': self.max_percent,
                'rms_percent': self.rms_percent, 'max_thrust_N': self.max_thrust_n,
                'points': self.points}

    def words(self) -> str:
        return (f'max {self.max_n:.2f} N ({self.max_percent:.1f} % of {self.max_thrust_n:.1f}'
                f' N), rms {self.rms_n:.2f} N ({self.rms_percent:.1f} %)')


def errors(predicted: np.ndarray, measured: np.ndarray, max_thrust: float) -> ErrorFigures:
    e = np.asarray(predicted, float) - np.asarray(measured, float)
    return ErrorFigures(float(np.max(np.abs(e))), float(np.sqrt(np.mean(e ** 2))),
                        float(max_thrust), int(e.size))
