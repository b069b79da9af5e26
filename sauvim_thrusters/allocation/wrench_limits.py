"""The attainable wrench: the largest pure force or torque along each axis, in each sign.

For a controlled axis k and a sign s, the largest t such that t e_k is produced within the
thrust bounds with every other controlled axis at zero is the linear program

    maximise  s a_k T   subject to   A_o T = 0,   lo <= T <= hi

(a_k the TCM row of axis k, A_o the other controlled rows; the uncontrolled axes are left
free, as the allocator leaves them). What a controller needs for anti-windup, as
``thruster_manager``'s ``maxWrench`` gives it. Solved by daqp (the allocator's solver) as an
LP, its proximal iterations forced (H = 0), then refined to the vertex: the thrusts off
their bounds solved exactly by least squares with the others fixed. Uncontrolled axes get 0.

Pure numpy + daqp; no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np

from ..vehicle.geometry import AXES

_OPTIMAL = 1
_EQUALITY = 5
LP_SETTINGS = {'eps_prox': 1e-2, 'primal_tol': 1e-12, 'iter_limit': 5000}
BOUND_TOLERANCE = 1e-9  # N: a thrust this close to a bound is on it


class WrenchLimitsError(RuntimeError):
    """The solver found no optimum for one of the LPs (the message names the axis)."""


@dataclass(frozen=True)
class WrenchLimits:
    """Per axis [Fx, Fy, Fz, Mx, My, Mz]: the largest pure positive (``maximum``) and most
    negative (``minimum``) wrench the thrusters give within their bounds (N, N m)."""

    maximum: np.ndarray
    minimum: np.ndarray


def _refine(row: np.ndarray, others: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            thrust: np.ndarray) -> float:
    """``row @ thrust`` at the vertex near ``thrust``: bound thrusts fixed, the free ones
    solving ``others T = 0`` closest to the solver's values."""
    at_bound = (thrust - lower < BOUND_TOLERANCE) | (upper - thrust < BOUND_TOLERANCE)
    fixed = np.clip(np.where(thrust - lower < upper - thrust, lower, upper), lower, upper)
    free = ~at_bound
    refined = np.where(at_bound, fixed, thrust)
    if free.any() and others.size:
        rhs = -others[:, at_bound] @ fixed[at_bound]
        residual = rhs - others[:, free] @ thrust[free]
        step = np.linalg.lstsq(others[:, free], residual, rcond=None)[0]
        refined[free] = np.clip(thrust[free] + step, lower[free], upper[free])
    return float(row @ refined)


def axis_limit(matrix: np.ndarray, axis: int, sign: float, lower: np.ndarray,
               upper: np.ndarray, name: str = '') -> float:
    """The LP of the module docstring for row ``axis`` of ``matrix`` (the controlled
    rows; ``name`` the axis, for the error), sign ``sign``: the attainable value (>= 0 for
    +1, <= 0 for -1)."""
    n = matrix.shape[1]
    row = matrix[axis]
    others = np.delete(matrix, axis, axis=0)
    if not np.any(upper > lower) or not np.any(row):
        return 0.0
    hessian = np.zeros((n, n))
    constraints = np.ascontiguousarray(others)
    bupper = np.concatenate([upper, np.zeros(others.shape[0])])
    blower = np.concatenate([lower, np.zeros(others.shape[0])])
    sense = np.concatenate([np.where(upper > lower, 0, _EQUALITY),
                            np.full(others.shape[0], _EQUALITY)]).astype(np.int32)
    thrust, _, flag, _ = daqp.solve(hessian, -sign * row, constraints, bupper, blower, sense,
                                    **LP_SETTINGS)
    if flag != _OPTIMAL:
        raise WrenchLimitsError(f'daqp could not solve the wrench-limit LP of '
                                f'{name or axis} {"+" if sign > 0 else "-"} (exit flag {flag})')
    value = _refine(row, others, lower, upper, np.asarray(thrust, dtype=float))
    return max(value, 0.0) if sign > 0 else min(value, 0.0)


def wrench_limits(full: np.ndarray, axis_index: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> WrenchLimits:
    """Limits of the controlled axes (``axis_index`` rows of the 6 x n TCM ``full``) within
    thrust bounds ``lower`` <= T <= ``upper``; 0 on the uncontrolled axes."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    matrix = np.asarray(full, dtype=float)[np.asarray(axis_index)]
    maximum, minimum = np.zeros(6), np.zeros(6)
    for k, axis in enumerate(axis_index):
        maximum[axis] = axis_limit(matrix, k, 1.0, lower, upper, AXES[axis])
        minimum[axis] = axis_limit(matrix, k, -1.0, lower, upper, AXES[axis])
    return WrenchLimits(maximum, minimum)
