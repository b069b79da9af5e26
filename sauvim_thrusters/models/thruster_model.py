"""Allocator- and estimator-side thruster models: the paper's lines (Fig. 5 and Fig. 6) or an
ESC model (esc_model), chosen per thruster by ``thrusters.<name>.model``.

Paper (``lines``): thrust to voltage is a pair of linear equations per thruster:
    v = v_dz_fwd + T / s_fwd   for T > 0
    v = -v_dz_rev + T / s_rev  for T < 0
    v = 0                      for T = 0
plus the thruster's voltage offset, clamped to the amplifier's +/-10 V. A thrust below
ZERO_THRUST is zero: solver round-off (1e-15 N) on an unused thruster must give 0 V, not
the edge of its dead zone, where the model jumps.
Thrust from shaft speed: T = k_fwd w|w| (w >= 0), k_rev w|w| (w < 0).

ESC (``esc``): thrust <-> normalised input at the thruster's supply voltage through its
identified curve, thrust from speed T = w|w| (c2 + c3 |w|).

The maps that run on every command or reading loop over the thrusters' floats in plain
Python. On 8 thrusters that costs 5-8 us a call here, 1.4-1.8x the numba kernels it
replaces (3-4 us) and a quarter of ten numpy calls on 8-element arrays (22-27 us), and it
saves numba's 0.5 s of import and ~140 MB per process; the ESC map costs 1.2-1.4x the
paper's (benchmarks/bench_thruster_models.py prints all of them from one run).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from typing import TYPE_CHECKING

from . import VOLTAGE_LIMIT
from .esc_model import EscCurve, EscTable

if TYPE_CHECKING:  # the models sit below the configuration they are built from
    from ..vehicle.config import SystemConfig

ZERO_THRUST = 1e-9  # N
# ESC tables kept for supplies seen before (allocator_node applies a battery supply many
# times a second, snapped to supply.SUPPLY_STEP, and a pack under a varying load comes back
# to the same ones): about 3 KB each, the least recently used dropped first.
TABLE_CACHE = 256

LINES, ESC = 'lines', 'esc'


def thrust_of_speed(w: float, forward_coeff: float, reverse_coeff: float) -> float:
    """T = k w|w| of one thruster (Fig. 6)."""
    return (forward_coeff if w >= 0.0 else reverse_coeff) * w * abs(w)


@dataclass(frozen=True)
class ThrusterModels:
    """Per-thruster model coefficients as arrays, in thruster order; ESC thrusters carry
    their curve (``esc_curves[i]``, None for the paper's lines) and supply voltage."""

    forward_slope: np.ndarray
    reverse_slope: np.ndarray
    forward_deadzone: np.ndarray
    reverse_deadzone: np.ndarray
    voltage_offset: np.ndarray
    forward_thrust_coeff: np.ndarray
    reverse_thrust_coeff: np.ndarray
    max_forward_thrust: np.ndarray
    max_reverse_thrust: np.ndarray
    esc_curves: tuple[EscCurve | None, ...] = ()
    supply_voltage: np.ndarray | None = None
    # Per thruster, the rows the per-command loops read (the voltage rows rebuilt by
    # set_supply_voltage; the speed rows do not depend on the supply).
    _voltage_rows: list = field(default_factory=list, repr=False, compare=False)
    _speed_rows: list = field(default_factory=list, repr=False, compare=False)
    _esc_tables: list = field(default_factory=list, repr=False, compare=False)
    _clamped: list = field(default_factory=lambda: [0], repr=False, compare=False)
    # Per thruster, the first thruster with the same ESC curve (None: the paper's lines):
    # thrusters of one kind at one supply share one table, derived once.
    _curve_groups: list = field(default_factory=list, init=False, repr=False,
                                compare=False)
    _line_rows: list = field(default_factory=list, init=False, repr=False,
                             compare=False)
    # (curve group, supply) -> (EscTable, its voltage row), TABLE_CACHE at most
    _derived: dict = field(default_factory=dict, init=False, repr=False,
                           compare=False)

    @staticmethod
    def from_config(cfg: SystemConfig) -> 'ThrusterModels':
        fields = ('forward_slope', 'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
                  'voltage_offset', 'forward_thrust_coeff', 'reverse_thrust_coeff',
                  'max_forward_thrust', 'max_reverse_thrust')
        curves = tuple(t.esc.curve if t.esc is not None else None for t in cfg.thrusters)
        supply = np.array([t.esc.supply_voltage if t.esc is not None else np.nan
                           for t in cfg.thrusters])
        return ThrusterModels(**{f: cfg.column(f) for f in fields}, esc_curves=curves,
                              supply_voltage=supply)

    def __post_init__(self):
        n = self.forward_slope.size
        if not self.esc_curves:
            object.__setattr__(self, 'esc_curves', (None,) * n)
        if self.supply_voltage is None:
            object.__setattr__(self, 'supply_voltage', np.full(n, np.nan))
        curves = self.esc_curves
        self._curve_groups[:] = [
            None if curve is None else
            next(j for j in range(i + 1) if curves[j] is not None and curves[j].same_as(curve))
            for i, curve in enumerate(curves)]
        self._speed_rows[:] = [
            (kf, kr, None) if curve is None else (*curve.forward_thrust_curve,
                                                  curve.reverse_thrust_curve)
            for kf, kr, curve in zip(self.forward_thrust_coeff.tolist(),
                                     self.reverse_thrust_coeff.tolist(), curves)]
        # (is_esc, ...) rows of thrust_to_voltage: the paper's (dead zone, slope) both ways
        # and the offset; ESC thrusters' come with their table (_esc_table)
        self._line_rows[:] = [
            (False, fdz, fs, rdz, rs, off)
            for fdz, fs, rdz, rs, off in zip(
                self.forward_deadzone.tolist(), self.forward_slope.tolist(),
                self.reverse_deadzone.tolist(), self.reverse_slope.tolist(),
                self.voltage_offset.tolist())]
        self.set_supply_voltage(self.supply_voltage)

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(LINES if c is None else ESC for c in self.esc_curves)

    @property
    def supply_clamped(self) -> int:
        """Times an ESC thruster's supply was outside its model's bound (and clamped)."""
        return self._clamped[0]

    def set_supply_voltage(self, supply) -> None:
        """Supply voltage of every thruster (ignored for the paper's lines): the nominal one
        from the config, or a battery reading."""
        supply = np.broadcast_to(np.asarray(supply, dtype=float),
                                 self.forward_slope.shape).copy()
        tables, rows = [], []
        for curve, group, s, line in zip(self.esc_curves, self._curve_groups,
                                         supply.tolist(), self._line_rows):
            if curve is None:
                tables.append(None)
                rows.append(line)
                continue
            if not (math.isfinite(s) and s > 0.0):
                raise ValueError(f'an ESC thruster needs a supply voltage > 0 V, got {s}')
            table, row = self._esc_table(curve, group, s)
            self._clamped[0] += int(table.clamped)
            tables.append(table)
            rows.append(row)
        object.__setattr__(self, 'supply_voltage', supply)
        self._esc_tables[:] = tables
        self._voltage_rows[:] = rows

    def _esc_table(self, curve: EscCurve, group: int, supply: float) -> tuple:
        """An ESC thruster's table at a supply and its row of thrust_to_voltage: the
        table's thrust range, knots' thrusts and inputs and the segment slopes (a 0 at the
        end: the full-throttle thrust itself falls past the last knot)."""
        key = (group, supply)
        derived = self._derived
        found = derived.pop(key, None)
        if found is None:
            table = EscTable.of(curve, supply)
            found = (table, (True, table.thrusts[0], table.thrusts[-1], table.thrusts,
                             table.inputs, (*table.input_per_newton, 0.0)))
            if len(derived) >= TABLE_CACHE:
                del derived[next(iter(derived))]
        derived[key] = found  # the most recently used last
        return found

    @property
    def esc_tables(self) -> tuple[EscTable | None, ...]:
        return tuple(self._esc_tables)

    def thrust_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(max reverse, max forward) thrust the models can give now: the paper's from the
        config, an ESC thruster's at full throttle at its current supply."""
        rev, fwd = self.max_reverse_thrust.copy(), self.max_forward_thrust.copy()
        for i, table in enumerate(self._esc_tables):
            if table is not None:
                rev[i], fwd[i] = table.max_reverse_thrust, table.max_forward_thrust
        return rev, fwd

    def _per_thruster(self, values) -> list:
        values = np.asarray(values, dtype=float)
        if values.shape != self.forward_slope.shape:
            raise ValueError(f'expected {self.forward_slope.size} values, one per thruster, '
                             f'got shape {values.shape}')
        return values.tolist()

    def thrust_to_voltage(self, thrust: np.ndarray) -> np.ndarray:
        out = []
        for t, (is_esc, a, b, c, d, e) in zip(self._per_thruster(thrust), self._voltage_rows):
            if is_esc:  # EscTable.input_for, inline: thrust range a..b, knots c -> d
                if t > ZERO_THRUST or t < -ZERO_THRUST:
                    if t > b:
                        t = b
                    elif t < a:
                        t = a
                    j = bisect_right(c, t)
                    out.append(d[j - 1] + (t - c[j - 1]) * e[j])
                else:  # also NaN
                    out.append(0.0)
                continue
            if t > ZERO_THRUST:  # the paper's lines: dead zone, slope a, b / c, d; offset e
                x = a + t / b
            elif t < -ZERO_THRUST:
                x = -c + t / d
            else:  # also NaN
                x = 0.0
            x += e
            out.append(VOLTAGE_LIMIT if x > VOLTAGE_LIMIT else
                       -VOLTAGE_LIMIT if x < -VOLTAGE_LIMIT else x)
        return np.array(out)

    def voltage_to_thrust(self, voltage: np.ndarray) -> np.ndarray:
        """Inverse of thrust_to_voltage; 0 inside the dead zone."""
        v = np.asarray(voltage, dtype=float) - self.voltage_offset
        fwd = np.maximum(v - self.forward_deadzone, 0.0) * self.forward_slope
        rev = np.minimum(v + self.reverse_deadzone, 0.0) * self.reverse_slope
        out = fwd + rev
        for i, table in enumerate(self._esc_tables):
            if table is not None:
                out[i] = table.thrust_at(float(voltage[i]))
        return out

    def thrust_from_speed(self, speed: np.ndarray) -> np.ndarray:
        out = []
        for w, (kf, kr, reverse_curve) in zip(self._per_thruster(speed), self._speed_rows):
            if reverse_curve is None:
                out.append((kf if w >= 0.0 else kr) * w * abs(w))
            else:  # ESC: (c2, c3) forward in kf, kr; reverse (c2, c3)
                c2, c3 = (kf, kr) if w >= 0.0 else reverse_curve
                a = abs(w)
                out.append(w * a * (c2 + c3 * a))
        return np.array(out)

    def speed_from_thrust(self, thrust: np.ndarray) -> np.ndarray:
        thrust = np.asarray(thrust, dtype=float)
        k = np.where(thrust >= 0.0, self.forward_thrust_coeff, self.reverse_thrust_coeff)
        out = np.sign(thrust) * np.sqrt(np.abs(thrust) / k)
        for i, curve in enumerate(self.esc_curves):
            if curve is not None:
                out[i] = float(curve.speed_of_thrust(thrust[i]))
        return out
