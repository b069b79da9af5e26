"""ESC thruster model: a hobby-class thruster (Blue Robotics T200/T500) on an open-loop ESC.

The paper's thrusters sit behind current-mode amplifiers, so thrust is a pair of lines in
the input past a dead zone. An open-loop ESC sets the motor's average voltage, duty x
supply: the shaft speed at a throttle rises with the supply voltage (about as its square
root under a propeller load), and thrust against throttle is convex, asymmetric and
moves by 60-80 % between 10 and 20 V. Thrust against shaft speed does not depend on the
supply (the propeller sees only its speed), but T / w^2 rises about 10 % over the range.

The model, per thruster:

* the input is the normalised throttle, the same +-10 V ``cmd_voltage`` as the paper's
  amplifiers (+-10 V = full forward / reverse throttle; the PWM pulse is the driver's
  business, see ``PwmMap``);
* a measured shaft-speed table ``w[j, k]`` at supply voltages ``s_j`` and input knots
  ``v_k`` (a bench table per supply, sampled on the knots); at a supply ``S`` the speed
  at each knot is the quadratic (Lagrange) interpolation in S of the three nearest
  supplies (linear with two), made monotone again; between knots it is linear in the
  input. Outside the measured supplies the two nearest are extrapolated linearly up to
  ``SUPPLY_MARGIN`` V; beyond that the supply is clamped to the bound and counted;
* thrust from speed ``T = w|w| (c2 + c3 |w|)`` per direction, one curve for every supply
  (Fig. 6 with the rise of T / w^2);
* thrust at an input is piecewise linear between the knots' thrusts ``T(w_k(S))``, so the
  inverse (thrust -> input) is exact where the curve rises, saturates at full throttle and
  gives 0 V for 0 N; inside the dead band the smallest thrust maps to its edge.

Why this representation (measured on the Blue Robotics T200 tables, leave one supply out:
benchmarks/esc_representations.py, docs/esc_thrusters.md): a physical duty x supply = a w +
b w^2 motor model misses the held-out supplies by 10-12 % of max thrust (at 20 V the ESC
gives little more part-throttle thrust than at 16 V), the thrust table interpolated
linearly in the supply by up to 5.9 %, quadratically by 4.1 %; the speed table on 1 V knots,
quadratic in the supply, through the one thrust-speed curve, stays within 2.5 % (1.2 % rms).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass

import numpy as np

INPUT_LIMIT = 10.0   # V of normalised input at full throttle (the amplifiers' +-10 V)
SUPPLY_MARGIN = 1.0  # V: linear extrapolation allowed beyond the measured supplies
ZERO_THRUST = 1e-9   # N: below it a command is zero thrust, 0 V (as the paper's model)
# Ties between knots' thrusts (a flat stretch of the table) resolve toward full throttle.
_TIE_BREAK = 1e-9    # N per knot


@dataclass(frozen=True)
class PwmMap:
    """Normalised input <-> ESC pulse width: 0 V is ``neutral``, +10 V ``forward``,
    -10 V ``reverse`` (a reversed ESC has forward below neutral)."""

    neutral: float = 1500.0
    forward: float = 1900.0
    reverse: float = 1100.0

    def __post_init__(self):
        if not (self.forward - self.neutral) * (self.reverse - self.neutral) < 0.0:
            raise ValueError(f'PWM forward ({self.forward:g} us) and reverse '
                             f'({self.reverse:g} us) must lie on opposite sides of neutral '
                             f'({self.neutral:g} us)')

    def to_pwm(self, input_v) -> np.ndarray:
        v = np.clip(np.asarray(input_v, dtype=float), -INPUT_LIMIT, INPUT_LIMIT)
        span = np.where(v >= 0.0, self.forward - self.neutral, self.neutral - self.reverse)
        return self.neutral + v / INPUT_LIMIT * span

    def to_input(self, pwm_us) -> np.ndarray:
        """Input for pulse widths; beyond the full-throttle pulses it is clamped to +-10 V."""
        p = np.asarray(pwm_us, dtype=float) - self.neutral
        fwd = self.forward - self.neutral
        same_side = np.sign(p) == np.sign(fwd)
        v = np.where(same_side, p / fwd, -p / (self.reverse - self.neutral)) * INPUT_LIMIT
        return np.clip(v, -INPUT_LIMIT, INPUT_LIMIT)


@dataclass(frozen=True)
class EscCurve:
    """One thruster's identified ESC model (the ``thrusters.<name>.esc.*`` parameters)."""

    supply_voltages: np.ndarray  # (m,) V, increasing
    input_knots: np.ndarray      # (k,) V, increasing, from -10 to +10
    speed_table: np.ndarray      # (m, k) rad/s, non-decreasing along the knots
    forward_thrust_curve: tuple[float, float]  # (c2, c3): T = c2 w^2 + c3 w^3, w >= 0
    reverse_thrust_curve: tuple[float, float]  # (c2, c3): T = -(c2 w^2 + c3 |w|^3), w < 0

    def __post_init__(self):
        s, v, w = (np.asarray(a, dtype=float) for a in
                   (self.supply_voltages, self.input_knots, self.speed_table))
        object.__setattr__(self, 'supply_voltages', s)
        object.__setattr__(self, 'input_knots', v)
        object.__setattr__(self, 'speed_table', w.reshape(len(s), len(v)) if w.size ==
                           len(s) * len(v) else w)
        problem = curve_problem(self.supply_voltages, self.input_knots, self.speed_table,
                                self.forward_thrust_curve, self.reverse_thrust_curve)
        if problem:
            raise ValueError(problem[1])
        # What a table at a new supply needs besides the supply (allocator_node derives one
        # per battery reading that moved): the knots' sides, each knot's thrust-curve
        # coefficients (its speed has the knot's sign) and tie-break ramp.
        k = np.arange(len(v), dtype=float)
        forward_side = v >= 0.0
        set_ = object.__setattr__
        set_(self, '_supplies', s.tolist())
        set_(self, '_forward', np.flatnonzero(v > 0.0))
        set_(self, '_reverse', np.flatnonzero(v < 0.0)[::-1])  # outward from neutral
        set_(self, '_neutral', np.flatnonzero(v == 0.0))
        set_(self, '_knot_c2', np.where(forward_side, self.forward_thrust_curve[0],
                                        self.reverse_thrust_curve[0]))
        set_(self, '_knot_c3', np.where(forward_side, self.forward_thrust_curve[1],
                                        self.reverse_thrust_curve[1]))
        set_(self, '_ramp', (k - int(np.argmin(np.abs(v)))) * _TIE_BREAK)
        set_(self, '_input_steps', np.diff(v))
        set_(self, '_inputs', tuple(v.tolist()))

    def same_as(self, other: 'EscCurve') -> bool:
        """The same model (equal values): its tables at a supply are the same."""
        return (tuple(self.forward_thrust_curve) == tuple(other.forward_thrust_curve)
                and tuple(self.reverse_thrust_curve) == tuple(other.reverse_thrust_curve)
                and all(np.array_equal(a, b) for a, b in (
                    (self.supply_voltages, other.supply_voltages),
                    (self.input_knots, other.input_knots),
                    (self.speed_table, other.speed_table))))

    @property
    def supply_range(self) -> tuple[float, float]:
        return float(self.supply_voltages[0]), float(self.supply_voltages[-1])

    def bounded_supply(self, supply: float) -> tuple[float, bool]:
        """The supply the model is evaluated at, and whether it was clamped."""
        lo, hi = self.supply_range
        bounded = min(max(supply, lo - SUPPLY_MARGIN), hi + SUPPLY_MARGIN)
        return bounded, bounded != supply

    def speeds_at(self, supply: float) -> np.ndarray:
        """Shaft speed at every knot at this supply (already bounded, see bounded_supply).

        Inside the measured supplies: in the bracket [s_j-1, s_j] the quadratics through
        (s_j-2, s_j-1, s_j) and (s_j-1, s_j, s_j+1), blended linearly across the bracket
        (continuous in the supply, exact at every measured one); outside: the line
        through the two nearest supplies. Both are weights on at most four consecutive
        rows of the table, worked out on floats, then one product with those rows."""
        s = self._supplies
        m = len(s)
        if m == 1:
            first, weights = 0, [1.0]
        elif supply <= s[0] or supply >= s[-1] or m == 2:
            first = 0 if supply <= s[0] or m == 2 else m - 2
            weights = _lagrange_weights(s[first:first + 2], supply)
        else:
            j = bisect_left(s, supply)  # s[j-1] < supply <= s[j]
            parts = []
            if j - 2 >= 0:
                parts.append((j - 2, _lagrange_weights(s[j - 2:j + 1], supply)))
            if j + 1 < m:
                parts.append((j - 1, _lagrange_weights(s[j - 1:j + 2], supply)))
            if len(parts) == 2:
                t = (supply - s[j - 1]) / (s[j] - s[j - 1])
                (first, low), (_, high) = parts
                weights = [(1.0 - t) * low[0], (1.0 - t) * low[1] + t * high[0],
                           (1.0 - t) * low[2] + t * high[1], t * high[2]]
            else:
                first, weights = parts[0]
        w = np.dot(weights, self.speed_table[first:first + len(weights)])
        return self._monotone_from_neutral(w)

    def _monotone_from_neutral(self, w: np.ndarray) -> np.ndarray:
        """Speeds non-decreasing in the input: outward from neutral each side keeps its
        sign and never falls back (interpolation weights may be negative)."""
        fwd, rev = self._forward, self._reverse
        w[fwd] = np.maximum.accumulate(np.maximum(w[fwd], 0.0))
        w[rev] = -np.maximum.accumulate(np.maximum(-w[rev], 0.0))
        w[self._neutral] = 0.0
        return w

    def thrust_of_speed(self, speed) -> np.ndarray:
        w = np.asarray(speed, dtype=float)
        a = np.abs(w)
        c2 = np.where(w >= 0.0, self.forward_thrust_curve[0], self.reverse_thrust_curve[0])
        c3 = np.where(w >= 0.0, self.forward_thrust_curve[1], self.reverse_thrust_curve[1])
        return w * a * (c2 + c3 * a)

    def speed_of_thrust(self, thrust) -> np.ndarray:
        """Inverse of thrust_of_speed (Newton from the quadratic's root: 6 steps reach
        round-off over the T200's range)."""
        t = np.asarray(thrust, dtype=float)
        fwd = t >= 0.0
        c2 = np.where(fwd, self.forward_thrust_curve[0], self.reverse_thrust_curve[0])
        c3 = np.where(fwd, self.forward_thrust_curve[1], self.reverse_thrust_curve[1])
        target = np.abs(t)
        a = np.sqrt(target / c2)
        for _ in range(6):
            f = a * a * (c2 + c3 * a) - target
            a = np.maximum(a - f / np.maximum(a * (2.0 * c2 + 3.0 * c3 * a), 1e-300), 0.0)
        return np.where(fwd, a, -a)

    def thrust_knots(self, supply: float) -> np.ndarray:
        """Thrust at every knot at this supply: non-decreasing, strictly outside the dead
        band (ties broken toward full throttle)."""
        w = self.speeds_at(supply)
        a = np.abs(w)
        t = w * a * (self._knot_c2 + self._knot_c3 * a)  # thrust_of_speed, knot by knot
        return t + np.where(t != 0.0, self._ramp, 0.0)


def _lagrange_weights(x: list[float], at: float) -> list[float]:
    """Weights of the Lagrange polynomial through the points x, evaluated at ``at``."""
    out = []
    for i, xi in enumerate(x):
        weight = 1.0
        for j, xj in enumerate(x):
            if j != i:
                weight *= (at - xj) / (xi - xj)
        out.append(weight)
    return out


def curve_problem(supply_voltages, input_knots, speed_table, forward_thrust_curve,
                  reverse_thrust_curve) -> tuple[str, str] | None:
    """(field, problem) of the first inconsistency in an ESC curve's values, or None."""
    s, v, w = (np.asarray(a, dtype=float) for a in
               (supply_voltages, input_knots, speed_table))
    if s.ndim != 1 or len(s) < 1 or not np.all(np.isfinite(s)) or np.any(s <= 0.0):
        return 'supply_voltages', 'must list at least one supply voltage, each > 0 V'
    if np.any(np.diff(s) <= 0.0):
        return 'supply_voltages', 'must be strictly increasing'
    if v.ndim != 1 or len(v) < 3 or np.any(np.diff(v) <= 0.0):
        return 'input_knots', 'must be at least 3 strictly increasing input voltages'
    if abs(v[0] + INPUT_LIMIT) > 1e-9 or abs(v[-1] - INPUT_LIMIT) > 1e-9 or 0.0 not in v:
        return 'input_knots', f'must run from -{INPUT_LIMIT:g} to +{INPUT_LIMIT:g} V and ' \
            'include 0 V'
    if w.shape != (len(s), len(v)):
        return 'speed_table', (f'must hold {len(s)} x {len(v)} = {len(s) * len(v)} speeds '
                               f'(one row of input_knots per supply voltage), got {w.size}')
    if not np.all(np.isfinite(w)):
        return 'speed_table', 'must be finite'
    for j in range(len(s)):
        row = w[j]
        if np.any(np.diff(row) < 0.0) or np.any(row[v < 0.0] > 0.0) or \
                np.any(row[v > 0.0] < 0.0) or row[v == 0.0][0] != 0.0:
            falls = np.flatnonzero(np.diff(row) < 0.0)
            k = int(falls[0]) + 1 if falls.size else int(np.argmin(np.abs(v)))
            return 'speed_table', (f'row {j + 1} ({s[j]:g} V) must rise with the input '
                                   f'through 0 at 0 V (column {k + 1}, {v[k]:g} V)')
    for name, coeffs in (('forward_thrust_curve', forward_thrust_curve),
                         ('reverse_thrust_curve', reverse_thrust_curve)):
        if len(coeffs) != 2:
            return name, f'must be [c2, c3], got {len(coeffs)} values'
        c2, c3 = (float(c) for c in coeffs)
        if not (math.isfinite(c2) and math.isfinite(c3)) or c2 <= 0.0 or c3 < -c2 / max(
                float(np.abs(w).max()), 1.0):
            return name, ('must be [c2, c3] with c2 > 0 and T = c2 w^2 + c3 w^3 rising over '
                          'the table\'s speeds')
    return None


@dataclass(frozen=True)
class EscTable:
    """One ESC thruster at one supply: its knots' thrusts and inputs as Python floats, for
    the per-command maps (a loop over 8 floats beats ten numpy calls on 8-element arrays:
    see benchmarks/bench_thruster_models.py)."""

    supply: float         # V, as asked
    bounded_supply: float  # V, where the model was evaluated
    inputs: tuple[float, ...]
    thrusts: tuple[float, ...]  # non-decreasing, strictly outside the dead band
    input_per_newton: tuple[float, ...]  # slope of segment j (knots j-1, j); 0 when flat
    newton_per_input: tuple[float, ...]

    @staticmethod
    def of(curve: EscCurve, supply: float) -> 'EscTable':
        bounded, _ = curve.bounded_supply(supply)
        t = curve.thrust_knots(bounded)
        dt, dv = np.diff(t), curve._input_steps
        inv = np.divide(dv, dt, out=np.zeros_like(dt), where=dt > 0.0)
        return EscTable(float(supply), float(bounded), curve._inputs, tuple(t.tolist()),
                        (0.0, *inv.tolist()), (0.0, *(dt / dv).tolist()))

    @property
    def clamped(self) -> bool:
        return self.bounded_supply != self.supply

    @property
    def max_forward_thrust(self) -> float:
        return self.thrusts[-1]

    @property
    def max_reverse_thrust(self) -> float:
        return -self.thrusts[0]

    def input_for(self, thrust: float) -> float:
        """The input for a thrust: exact inverse of thrust_at where the curve rises,
        +-10 V beyond the full-throttle thrusts, 0 V for 0 N (and NaN)."""
        t = self.thrusts
        if not (thrust > ZERO_THRUST or thrust < -ZERO_THRUST):
            return 0.0
        if thrust >= t[-1]:
            return self.inputs[-1]
        if thrust <= t[0]:
            return self.inputs[0]
        j = bisect_right(t, thrust)
        return self.inputs[j - 1] + (thrust - t[j - 1]) * self.input_per_newton[j]

    def thrust_at(self, input_v: float) -> float:
        v = self.inputs
        if not input_v == input_v:  # NaN
            return 0.0
        if input_v >= v[-1]:
            return self.thrusts[-1]
        if input_v <= v[0]:
            return self.thrusts[0]
        j = bisect_right(v, input_v)
        return self.thrusts[j - 1] + (input_v - v[j - 1]) * self.newton_per_input[j]


class EscBank:
    """The ESC thrusters of a vehicle at their supplies (each thruster's own EscTable),
    with the count of evaluations at a supply outside the model's bound."""

    def __init__(self, curves, supply):
        self.curves = tuple(curves)
        self.supply_clamped = 0
        self.tables: tuple[EscTable, ...] = ()
        self.set_supply(supply)

    def set_supply(self, supply) -> None:
        supply = np.broadcast_to(np.asarray(supply, dtype=float), (len(self.curves),))
        if not np.all(np.isfinite(supply)) or np.any(supply <= 0.0):
            raise ValueError(f'supply voltages must be finite and > 0 V, got {supply}')
        self.tables = tuple(EscTable.of(c, float(s)) for c, s in zip(self.curves, supply))
        self.supply_clamped += sum(t.clamped for t in self.tables)

    @property
    def supply(self) -> np.ndarray:
        return np.array([t.supply for t in self.tables])

    @property
    def max_forward_thrust(self) -> np.ndarray:
        return np.array([t.max_forward_thrust for t in self.tables])

    @property
    def max_reverse_thrust(self) -> np.ndarray:
        return np.array([t.max_reverse_thrust for t in self.tables])

    def input_for(self, thrust) -> np.ndarray:
        return np.array([t.input_for(x) for t, x in
                         zip(self.tables, np.asarray(thrust, dtype=float).tolist())])

    def thrust_at(self, input_v) -> np.ndarray:
        return np.array([t.thrust_at(x) for t, x in
                         zip(self.tables, np.asarray(input_v, dtype=float).tolist())])
