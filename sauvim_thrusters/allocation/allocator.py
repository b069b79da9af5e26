"""Thrust allocation: body wrench -> per-thruster thrusts within bounds.

``ConstrainedAllocator`` (what ``make_allocator`` returns) solves, over the
thrusters that are available,

1. when the commanded wrench B is attainable: A T = B exactly, lo <= T <= hi,
   minimising the secondary objective (weighted thrust norm, or electrical power);
2. when it is not: min || W (A T - B) ||^2 over lo <= T <= hi, W = axis priority
   weights; the achieved wrench and the shortfall are reported.

Both are convex QPs solved by daqp (a dual active-set solver) on persistent
``daqp.Model`` workspaces built once per configuration; (2) carries a 1e-9 relative
Tikhonov term that breaks ties among thrusts of equal error (with min_power, by the
mean of the forward and reverse weights). The weighted
pseudo-inverse is tried first: when it lies within the bounds it is the exact
optimum of (1) and no solver is needed (the paper's Eq. 5-6 with weights).
With dead-zone avoidance on, the nullspace (Eq. 8-9) moves thrusters out of
(0, min_thrust) while the wrench stays the same, when the bounds allow it.

Pure numpy + daqp; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import daqp
import numpy as np

from ..vehicle.config import SystemConfig
from ..vehicle.geometry import AXES, RANK_TOLERANCE, describe_direction

# How the thrusts were found (AllocationResult.method).
CLOSED_FORM = 'closed_form'  # weighted pseudo-inverse, within the bounds: exact and optimal
EXACT_QP = 'exact_qp'  # QP with A T = B: exact, optimal secondary objective
LEAST_SQUARES_QP = 'least_squares_qp'  # beyond the thrusters: least weighted wrench error
# Exact, from least squares on the thrusters off their bounds after the QPs fell short on an
# ill-conditioned geometry; the secondary objective is not minimised.
EXACT_POLISHED = 'exact_polished'
FALLBACK = 'fallback'  # solver failure: pseudo-inverse scaled into the bounds
NO_THRUSTERS = 'no_thrusters'  # nothing available: zero thrust

# Singular values below this count as zero whatever the largest one (a TCM of moment arms
# of 1e-300 m spans nothing).
SINGULAR_FLOOR = 1e-12
# A wrench error up to this (N, N m) counts as reproduced; the benchmark and tests check 1e-6.
EXACT_TOLERANCE = 1e-6
# Tikhonov term of the least-squares QP relative to the largest singular value squared of
# W A: picks the least secondary cost among thrusts of (nearly) equal wrench error and
# makes the Hessian positive definite for daqp with a condition number it handles
# (smaller terms, measured, give it wrong active sets). Its effect on the wrench error is
# about REGULARIZATION cond(W A)^2 relative: 1e-8 on SAUVIM.
REGULARIZATION = 1e-9
# Above this relative effect, up to MAX_REFINEMENTS proximal steps remove it.
REFINE_ABOVE = 1e-7
MAX_REFINEMENTS = 6
SOLVER_SETTINGS = {'primal_tol': 1e-10, 'iter_limit': 1000}
_OPTIMAL = 1  # daqp exit flag
# Sense flags of the daqp constraints.
_INEQUALITY = 0
_EQUALITY = 5
# Pseudo-inverse overshoot of the bounds (fraction of the norm of the thrust range) above
# which the least-squares QP is tried first. Measured on the benchmark set: 93 % of the
# commands beyond the thrusters overshoot more, 13 % of the attainable ones that need a QP.
LEAST_SQUARES_FIRST_OVERSHOOT = 0.05
# Least-squares weighted error, relative to the longest attainable weighted wrench, below
# which the command may be attainable after all (the exact QP then decides).
NEARLY_ATTAINABLE = 1e-3
# Pseudo-inverse overshoot (squared, N^2) beyond which a command is scaled down to a largest
# component of RESCALED_WRENCH before allocation: far beyond any thruster, and its squares
# would overflow.
HUGE_OVERSHOOT = 1e18
RESCALED_WRENCH = 1e6
# Thrusts this close to a bound (N) count as on it when polishing.
POLISH_BOUND = 1e-9
# Dead-zone search: most QPs tried per command before giving up and reporting it.
MAX_DEADBAND_SOLVES = 32
# Mode of a thruster in the dead-zone search: off, forward beyond min, reverse beyond min.
_ZERO, _FORWARD, _REVERSE = 0, 1, 2


@dataclass(slots=True)
class AllocationResult:
    thrust: np.ndarray  # (n,) N
    achieved: np.ndarray  # (6,) full A T of the thrusts, N and N m
    saturated: bool  # the commanded wrench could not be met on the controlled axes
    # (6,) commanded minus achieved on the controlled axes when saturated, else zero;
    # zero on the uncontrolled axes. What a controller's anti-windup needs.
    shortfall: np.ndarray
    weighted_error: float  # || W (A T - B) || over the controlled axes
    method: str  # CLOSED_FORM, EXACT_QP, EXACT_POLISHED, LEAST_SQUARES_QP, FALLBACK, NO_THRUSTERS
    # Dead-zone avoidance was on, some thruster ended up in (0, min_thrust) and the
    # nullspace search found no exact band-free thrusts within the bounds.
    deadband_unavoidable: bool = False


def thrust_bounds(cfg: SystemConfig, capacity: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Lower (reverse, negative) and upper (forward) thrust bounds scaled by capacity."""
    cap = cfg.column('capacity') if capacity is None else np.asarray(capacity, dtype=float)
    return -cfg.column('max_reverse_thrust') * cap, cfg.column('max_forward_thrust') * cap


def objective_weights(cfg: SystemConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per-thruster cost weights of forward and reverse thrust: cost = sum w T^2.

    min_thrust: the configured ``weight`` both ways. min_power: 1 / slope^2 of the
    thrust-to-voltage model (paper Fig. 5), forward and reverse slope. T / slope is
    the amplifier command above the dead zone, proportional to the motor current
    above friction in a current-mode amplifier, so the cost is the copper (I^2 R)
    loss up to each amplifier's gain. Reverse slopes are smaller (SAUVIM: 2.3 to 2.8
    times), so reverse thrust costs 5 to 8 times as much per N^2.
    """
    if cfg.objective == 'min_power':
        return 1.0 / cfg.column('forward_slope') ** 2, 1.0 / cfg.column('reverse_slope') ** 2
    weight = cfg.column('weight')
    return weight, weight.copy()


def deadband_count(thrust: np.ndarray, min_thrust: np.ndarray,
                   tolerance: float = 1e-9) -> int:
    """Thrusters commanded strictly between 0 and their min_thrust (either direction)."""
    magnitude = np.abs(thrust)
    return int(np.count_nonzero((magnitude > tolerance) & (magnitude < min_thrust - tolerance)))


# The per-command arithmetic around the solver, on 6 to 24 numbers: one matrix product
# each in numpy, the rest on Python floats (a numpy call costs about 0.5 us whatever its
# size: measured, benchmarks/bench_allocation.py --kernels; numba-compiled loops were quicker
# still but cost every allocating process 0.5 s of start-up and about 140 MB:
# docs/runtime.md).

def screen(linear: np.ndarray, b: np.ndarray, lo: list, hi: list,
           outside_start: int) -> tuple[np.ndarray, float, float]:
    """(linear @ b, squared distance of its first len(lo) entries, the pseudo-inverse, from
    the bounds (NaN if any is NaN), squared norm of the entries from outside_start).
    ``lo``/``hi`` are lists."""
    out = linear @ b
    values = out.tolist()
    overshoot = 0.0
    for v, lower, upper in zip(values, lo, hi):
        if v > upper:
            overshoot += (v - upper) * (v - upper)
        elif v < lower:
            overshoot += (v - lower) * (v - lower)
        elif v != v:  # NaN
            overshoot = v
    outside = 0.0
    for v in values[outside_start:]:
        outside += v * v
    return out, overshoot, outside


def evaluate(full: np.ndarray, t: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             b: np.ndarray, controlled: np.ndarray | None, w: list, exact_squared: float
             ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Clips t into [lo, hi] in place (solvers keep inactive bounds only to their
    tolerance); then (achieved = full @ t (6), shortfall (6: b - achieved on the controlled
    axes when that misses by more than sqrt(exact_squared), else 0), squared error, weighted
    error). ``controlled`` None: all six axes; ``w`` the axis weights as a list."""
    np.minimum(np.maximum(t, lo, out=t), hi, out=t)  # NaN stays NaN, and the squared error
    achieved = full @ t
    e = b - (achieved if controlled is None else achieved[controlled])
    squared = 0.0
    weighted = 0.0
    for x, weight in zip(e.tolist(), w):
        squared += x * x
        weighted += (weight * x) * (weight * x)
    shortfall = np.zeros(6)
    if squared > exact_squared:
        if controlled is None:
            shortfall[:] = e
        else:
            shortfall[controlled] = e
    return achieved, shortfall, squared, math.sqrt(weighted)


class _Model:
    """A persistent daqp workspace; ``solve`` returns (x, exitflag)."""

    def __init__(self, H, f, A, bupper, blower, sense):
        # Contiguous float64/int32 arrays, kept alive as long as the workspace.
        self._data = [np.ascontiguousarray(a, dtype=float) for a in (H, f, A, bupper, blower)]
        self._data.append(np.ascontiguousarray(sense, dtype=np.int32))
        self.model = daqp.Model()
        self.model.settings = SOLVER_SETTINGS
        flag, _ = self.model.setup(*self._data)
        if flag < 0:
            raise ValueError(f'daqp setup failed (exit flag {flag})')

    def solve(self):
        x, _, flag, _ = self.model.solve()
        return x, flag


class ConstrainedAllocator:
    """Exact/optimal bounded allocation over the available thrusters (see module doc).

    ``tcm`` is the full 6 x n TCM, ``controlled`` the indices of the controlled axes,
    ``lower``/``upper`` the thrust bounds (equal bounds, e.g. 0/0, take the thruster
    out), ``forward_weight``/``reverse_weight`` the secondary cost per N^2,
    ``axis_weights`` (6) the priority weights of the wrench error, ``min_thrust``
    (n) the dead-band edges when dead-zone avoidance is on, else None.
    """

    def __init__(self, tcm: np.ndarray, controlled, lower: np.ndarray, upper: np.ndarray,
                 forward_weight: np.ndarray, reverse_weight: np.ndarray,
                 axis_weights, min_thrust: np.ndarray | None = None):
        self.tcm = np.asarray(tcm, dtype=float)
        self.controlled = np.ascontiguousarray(controlled, dtype=np.int64)
        self.axes = tuple(AXES[i] for i in self.controlled)
        self._all_axes = self.controlled.size == 6
        self.n = self.tcm.shape[1]
        self.lower = np.asarray(lower, dtype=float).copy()
        self.upper = np.asarray(upper, dtype=float).copy()
        self.active = np.flatnonzero(self.upper > self.lower)
        self.disabled = np.flatnonzero(self.upper <= self.lower)
        k = self.active.size
        m = self.controlled.size
        A = self.tcm[self.controlled][:, self.active]
        self._A = A
        self._full = np.ascontiguousarray(self.tcm[:, self.active])
        self._lo = self.lower[self.active]
        self._hi = self.upper[self.active]
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()  # for screen
        self._evaluated_axes = None if self._all_axes else self.controlled  # for evaluate
        self.lost_directions = list(self.axes)
        self.deadzone = min_thrust is not None and bool(np.any(np.asarray(min_thrust) > 0))
        w = np.asarray(axis_weights, dtype=float)[self.controlled]
        self._w = w
        self._w_list = w.tolist()
        self.rank = 0
        if k == 0:
            return
        qf = np.asarray(forward_weight, dtype=float)[self.active]
        qr = np.asarray(reverse_weight, dtype=float)[self.active]
        scale = max(float(np.max(qf)), float(np.max(qr)))
        qf, qr = qf / scale, qr / scale
        # Equality rows: A = U S V', A T = B  <=>  V_r' T = S_r^-1 U_r' B on the range of A.
        # Orthonormal rows keep daqp well conditioned when a singular value is small, and a
        # lost DOF leaves no redundant or all-zero row.
        u, s, vt = np.linalg.svd(A)
        rank = int(np.sum(s > max(RANK_TOLERANCE * s[0], SINGULAR_FLOOR))) if s.size else 0
        self.rank = rank
        self.lost_directions = [describe_direction(u[:, i], self.axes) for i in range(rank, m)]
        self._out_of_range = u[:, rank:].T if rank < m else None  # (m - r) x m
        self._to_range = u[:, :rank].T / s[:rank, None]  # r x m
        C = vt[:rank]
        # Weighted pseudo-inverse T = Q^-1/2 (A Q^-1/2)# B: the exact minimum of
        # sum q T^2 on A T = B, optimal whenever it lies within the bounds.
        # With asymmetric costs (min_power) it is not optimal, but still tells how far
        # outside the bounds the command is.
        self._split = not np.array_equal(qf, qr)
        root = 1.0 / np.sqrt(qf)
        wu, ws, wvt = np.linalg.svd(A * root[None, :], full_matrices=False)
        self._pinv = root[:, None] * ((wvt[:rank].T / ws[:rank]) @ wu[:, :rank].T)
        reach = np.maximum(self._hi, -self._lo)
        self._overshoot_limit = (LEAST_SQUARES_FIRST_OVERSHOOT * np.linalg.norm(reach)) ** 2
        # No attainable weighted wrench is longer than || W |A| reach ||.
        self._nearly_limit = NEARLY_ATTAINABLE * float(np.linalg.norm(w * (np.abs(A) @ reach)))
        # QP variables x: T itself, or for asymmetric costs T = p - r with p, r >= 0
        # (cost qf p^2 + qr r^2 is then exact: the optimum never uses both).
        if self._split:
            self._map = np.hstack([np.eye(k), -np.eye(k)])  # T = map @ x
            qx = np.concatenate([qf, qr])
        else:
            self._map = np.eye(k)
            qx = qf
        nx = qx.size
        self._x_lower, self._x_upper = self._x_bounds(self._lo, self._hi)
        Cx = C @ self._map
        sense = np.concatenate([np.full(nx, _INEQUALITY), np.full(rank, _EQUALITY)]
                               ).astype(np.int32)
        self._eq_upper = np.concatenate([self._x_upper, np.zeros(rank)])
        self._eq_lower = np.concatenate([self._x_lower, np.zeros(rank)])
        self._exact = _Model(np.diag(qx), np.zeros(nx), Cx, self._eq_upper, self._eq_lower,
                             sense)
        # Least squares over T (never split: p = r would be a flat direction), scaled so the
        # largest curvature is 1 (daqp's tolerances are absolute):
        #   0.5 T' (A' W^2 A / s1^2 + eps Q) T - (A' W^2 B / s1^2)' T
        # Q is the mean of the forward and reverse weights: it only breaks ties among
        # thrusts of equal wrench error.
        WA = w[:, None] * A
        sv = np.linalg.svd(WA, compute_uv=False)
        scale = sv[0] ** 2 if rank else 1.0
        weakest = sv[rank - 1] ** 2 / scale if rank else 1.0
        q_mean = 0.5 * (qf + qr)
        # The bias of the regularised optimum is about REGULARIZATION / weakest relative;
        # when that is not negligible, proximal steps (f shifted by -eps Q x_k) remove it.
        self._refinements = MAX_REFINEMENTS if REGULARIZATION > REFINE_ABOVE * weakest else 0
        self._ls_shift = REGULARIZATION * q_mean
        self._ls_gain = -WA.T * (w / scale)[None, :]  # f = gain @ B
        hessian = WA.T @ WA / scale + np.diag(self._ls_shift) if rank else np.diag(q_mean)
        # Everything linear in B in one product: pseudo-inverse, least-squares f, range
        # coordinates, out-of-range part.
        blocks = [self._pinv, self._ls_gain, self._to_range]
        if self._out_of_range is not None:
            blocks.append(self._out_of_range)
        self._linear = np.ascontiguousarray(np.vstack(blocks))
        edges = [0] + [int(e) for e in np.cumsum([len(block) for block in blocks])]
        self._pinv_rows, self._f_rows, self._range_rows = (
            slice(edges[0], edges[1]), slice(edges[1], edges[2]), slice(edges[2], edges[3]))
        self._outside_rows = slice(edges[3], None)
        self._ls_upper, self._ls_lower = self._hi.copy(), self._lo.copy()
        self._ls = _Model(hessian, np.zeros(k), np.zeros((0, k)), self._ls_upper,
                          self._ls_lower, np.full(k, _INEQUALITY, dtype=np.int32))
        if self.deadzone:
            self._min = np.asarray(min_thrust, dtype=float)[self.active]
            self._band = _Model(np.diag(qx), np.zeros(nx), Cx, self._eq_upper.copy(),
                                self._eq_lower.copy(), sense)
            self._band_upper = self._eq_upper.copy()
            self._band_lower = self._eq_lower.copy()

    def set_bounds(self, lower: np.ndarray, upper: np.ndarray) -> bool:
        """New thrust bounds in place (a battery's sag moves them every reading); False, and
        nothing changed, if they take a thruster in or out (then build a new allocator)."""
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if not np.array_equal(np.flatnonzero(upper > lower), self.active):
            return False
        self.lower, self.upper = lower.copy(), upper.copy()
        self._lo, self._hi = self.lower[self.active], self.upper[self.active]
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()  # for screen
        if self.active.size == 0:
            return True
        reach = np.maximum(self._hi, -self._lo)
        self._overshoot_limit = (LEAST_SQUARES_FIRST_OVERSHOOT * np.linalg.norm(reach)) ** 2
        self._nearly_limit = NEARLY_ATTAINABLE * float(
            np.linalg.norm(self._w * (np.abs(self._A) @ reach)))
        self._x_lower, self._x_upper = self._x_bounds(self._lo, self._hi)
        nx = self._x_upper.size
        self._eq_upper[:nx] = self._x_upper
        self._eq_lower[:nx] = self._x_lower
        self._ls_upper[:] = self._hi
        self._ls_lower[:] = self._lo
        self._ls.model.update(bupper=self._ls_upper, blower=self._ls_lower)
        return True

    def _x_bounds(self, t_lower: np.ndarray, t_upper: np.ndarray):
        """Bounds of the QP variables for thrust intervals [t_lower, t_upper]."""
        if not self._split:
            return t_lower.copy(), t_upper.copy()
        forward = np.maximum(t_lower, 0.0), np.maximum(t_upper, 0.0)
        reverse = np.maximum(-t_upper, 0.0), np.maximum(-t_lower, 0.0)
        return (np.concatenate([forward[0], reverse[0]]),
                np.concatenate([forward[1], reverse[1]]))

    def _solve_exact(self, model: _Model, upper, lower, rhs) -> np.ndarray | None:
        """Thrusts with A T = rhs (on the range) within the bounds in upper/lower, or None."""
        nx = self._x_upper.size
        upper[nx:] = rhs
        lower[nx:] = rhs
        model.model.update(bupper=upper, blower=lower)
        x, flag = model.solve()
        return self._thrusts(x) if flag == _OPTIMAL else None

    def _thrusts(self, x: np.ndarray) -> np.ndarray:
        if not self._split:
            return x
        k = self.active.size
        return x[:k] - x[k:]

    def allocate(self, wrench6: np.ndarray) -> AllocationResult:
        """Thrusts for a 6-axis wrench (uncontrolled axes ignored); ValueError if not finite.

        A command larger than RESCALED_WRENCH whose pseudo-inverse is beyond
        HUGE_OVERSHOOT is scaled down to a largest component of RESCALED_WRENCH first (at
        that size only its direction matters) and the result refers to the scaled command.
        """
        result = self._allocate(wrench6)
        if result is None:
            wrench6 = np.asarray(wrench6, dtype=float)
            scaled = wrench6 * min(1.0, RESCALED_WRENCH / float(np.max(np.abs(wrench6))))
            result = self._allocate(scaled)
            if result is None:  # a pseudo-inverse beyond floats even so: no thrust at all
                b = scaled if self._all_axes else scaled[self.controlled]
                result = self._finish(np.zeros(self.active.size), b, FALLBACK)
        return result

    def _allocate(self, wrench6: np.ndarray) -> AllocationResult | None:
        b = np.array(wrench6, dtype=float)  # a copy: the caller's array stays as it is
        if b.shape != (6,):  # another shape would broadcast silently
            raise ValueError(f'wrench must have 6 components, got shape {b.shape}')
        if not self._all_axes:
            b = b[self.controlled]
        if not all(map(math.isfinite, b.tolist())):  # before any product: inf * 0 is NaN
            raise ValueError(f'wrench must be finite, got {np.asarray(wrench6)!r}')
        if self.active.size == 0:
            return self._result(np.zeros(0), b, NO_THRUSTERS)
        linear, overshoot, outside = screen(self._linear, b, self._lo_list, self._hi_list,
                                            self._outside_rows.start)
        if not overshoot <= HUGE_OVERSHOOT:  # also NaN
            if not (math.isfinite(overshoot)
                    and max(map(abs, b.tolist())) <= RESCALED_WRENCH):
                return None  # a huge command (allocate scales it)
            # a moderate command on a geometry whose pseudo-inverse is huge (an arm of
            # 1e-7 m): least squares on the command as it is, below
        in_range = outside <= (1e-3 * EXACT_TOLERANCE) ** 2
        if in_range and overshoot == 0.0 and not self._split:
            return self._finish(linear[self._pinv_rows], b, CLOSED_FORM)
        # A pseudo-inverse far outside the bounds almost always means a wrench beyond the
        # thrusters: then least squares comes first and the infeasible exact QP is skipped.
        least_squares_first = not in_range or overshoot > self._overshoot_limit
        rhs = linear[self._range_rows]
        if not least_squares_first:
            exact = self._solve_exact(self._exact, self._eq_upper, self._eq_lower, rhs)
            if exact is not None:
                return self._finish(exact, b, EXACT_QP)
        f = linear[self._f_rows]
        self._ls.model.update(f=f)
        x, flag = self._ls.solve()
        for _ in range(self._refinements if flag == _OPTIMAL else 0):
            self._ls.model.update(f=f - self._ls_shift * x)
            refined, flag = self._ls.solve()
            change = refined - x
            x = refined
            if flag != _OPTIMAL or change @ change <= 1e-24 * (1.0 + x @ x):
                break
        if flag != _OPTIMAL:
            return self._finish(self._scaled_pinv(b), b, FALLBACK)
        result = self._finish(x, b, LEAST_SQUARES_QP)  # clipped: see evaluate
        if least_squares_first and in_range and result.weighted_error <= self._nearly_limit:
            # The regularisation leaves ~1e-6 on an attainable wrench: if the error is that
            # small, the exact QP decides.
            exact = self._solve_exact(self._exact, self._eq_upper, self._eq_lower, rhs)
            if exact is not None:
                return self._finish(exact, b, EXACT_QP)
        if in_range and result.saturated and result.weighted_error <= self._nearly_limit:
            polished = self._polish(x, b)
            if polished is not None:
                return self._finish(polished, b, EXACT_POLISHED)
        return result

    def _polish(self, t: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """Exact thrusts from ``t``: those on a bound held, the others solved by least
        squares; None if they leave the bounds or still miss.

        For geometry where a thruster of tiny effect must move far (a 2e-7 m arm, say):
        daqp's tolerances then call the exact QP infeasible and the least-squares QP's
        regularisation leaves more than EXACT_TOLERANCE.
        """
        held = (t <= self._lo + POLISH_BOUND) | (t >= self._hi - POLISH_BOUND)
        free = ~held
        if not np.count_nonzero(free):
            return None
        polished = t.copy()
        polished[free] = np.linalg.lstsq(self._A[:, free], b - self._A[:, held] @ t[held],
                                         rcond=None)[0]
        outside = np.maximum(self._lo - polished, polished - self._hi)
        if np.count_nonzero(outside > POLISH_BOUND):
            return None
        self._clip(polished)
        miss = self._A @ polished - b
        return polished if miss @ miss <= EXACT_TOLERANCE ** 2 else None

    def _finish(self, t: np.ndarray, b: np.ndarray, method: str) -> AllocationResult:
        result = self._result(t, b, method)
        if result is None:  # a solver returned NaN: never let it out
            t = np.zeros(self.active.size)
            result = self._result(t, b, FALLBACK)
        if self.deadzone and deadband_count(t, self._min) > 0:
            self._avoid_deadband(t, result)
        return result

    def _clip(self, t: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(t, self._lo, out=t), self._hi, out=t)

    def _result(self, t: np.ndarray, b: np.ndarray, method: str) -> AllocationResult | None:
        achieved, shortfall, squared, weighted = evaluate(
            self._full, t, self._lo, self._hi, b, self._evaluated_axes, self._w_list,
            EXACT_TOLERANCE ** 2)
        if self.disabled.size:
            thrust = np.zeros(self.n)
            thrust[self.active] = t
        else:
            thrust = t
        if method == CLOSED_FORM:
            # A right inverse of A within the bounds: exact by construction.
            return AllocationResult(thrust, achieved, False, np.zeros(6), 0.0, method)
        if not math.isfinite(squared):
            return None
        return AllocationResult(thrust, achieved, squared > EXACT_TOLERANCE ** 2, shortfall,
                                weighted, method)

    def _scaled_pinv(self, b: np.ndarray) -> np.ndarray:
        """Last resort, always within bounds: the pseudo-inverse scaled down uniformly."""
        t = self._pinv @ b
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = np.where(t > 0, self._hi / t, np.where(t < 0, self._lo / t, np.inf))
        return t * min(1.0, max(0.0, float(np.min(ratio))))

    def _avoid_deadband(self, t: np.ndarray, result: AllocationResult) -> None:
        """Nullspace search for the same wrench with no thruster in (0, min_thrust).

        Depth-first: a thruster in its band is restricted to forward >= min, reverse
        <= -min or off, the exact QP (same wrench, same secondary objective) is re-solved
        with that restriction, and the search goes on with the next thruster in its band,
        up to MAX_DEADBAND_SOLVES QPs per command. Updates ``result`` in place.
        """
        rhs = self._to_range @ (self._A @ t)
        budget = [MAX_DEADBAND_SOLVES]
        found = self._deadband_search(t, self._lo.copy(), self._hi.copy(), rhs, budget)
        if found is None:
            result.deadband_unavoidable = True
            return
        self._clip(found)
        moved = self._A @ (found - t)  # the nullspace step must not change the wrench
        if not math.isfinite(moved @ moved) or moved @ moved > EXACT_TOLERANCE ** 2:
            result.deadband_unavoidable = True
            return
        result.thrust[self.active] = found
        result.achieved = self._full @ found

    def _deadband_search(self, t, lo, hi, rhs, budget):
        magnitude = np.abs(t)
        band = np.flatnonzero((magnitude > 1e-9) & (magnitude < self._min - 1e-9))
        if band.size == 0:
            return t
        # Branch on the thruster deepest in its band (measured: fewest QPs): the side of
        # its sign, the other side, off.
        i = band[np.argmin(magnitude[band] / self._min[band])]
        sides = (_FORWARD, _REVERSE) if t[i] > 0 else (_REVERSE, _FORWARD)
        for mode in sides + (_ZERO,):
            lo_i, hi_i = self._mode_interval(i, mode, lo[i], hi[i])
            if lo_i > hi_i:
                continue
            if budget[0] <= 0:
                return None
            budget[0] -= 1
            trial_lo, trial_hi = lo.copy(), hi.copy()
            trial_lo[i], trial_hi[i] = lo_i, hi_i
            x_lo, x_hi = self._x_bounds(trial_lo, trial_hi)
            self._band_upper[:x_hi.size] = x_hi
            self._band_lower[:x_lo.size] = x_lo
            candidate = self._solve_exact(self._band, self._band_upper, self._band_lower, rhs)
            if candidate is None:
                continue
            found = self._deadband_search(candidate, trial_lo, trial_hi, rhs, budget)
            if found is not None:
                return found
        return None

    def _mode_interval(self, i: int, mode: int, lo: float, hi: float) -> tuple[float, float]:
        if mode == _FORWARD:
            return max(lo, self._min[i]), hi
        if mode == _REVERSE:
            return lo, min(hi, -self._min[i])
        return 0.0, 0.0


def make_allocator(cfg: SystemConfig, capacity: np.ndarray | None = None
                   ) -> ConstrainedAllocator:
    """The allocator for this configuration; ``capacity`` (n, 0..1) overrides the config's."""
    lower, upper = thrust_bounds(cfg, capacity)
    forward, reverse = objective_weights(cfg)
    return ConstrainedAllocator(cfg.geometry.full, cfg.geometry.axis_index, lower, upper,
                                forward, reverse, cfg.axis_weights,
                                cfg.column('min_thrust') if cfg.deadzone_avoidance else None)
