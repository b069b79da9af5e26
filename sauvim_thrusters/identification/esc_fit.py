"""Identification of an ESC thruster (esc_model.EscCurve) from bench tables, one per supply.

Per table (a PWM sweep at one supply voltage, see bluerobotics_table) the pulse becomes the
normalised input (+-10 V at the bench ESC's full-throttle pulses); the signed shaft speed
is made monotone in the input (pool-adjacent-violators: the ESC cannot turn slower at more
throttle, so a fall is noise) and sampled on the input knots; thrust against speed is one
least-squares curve T = w|w| (c2 + c3 |w|) per direction over every supply (Fig. 6).

Everything is judged on the data in the user's units: the thrust the model gives at every
measured point (N and % of that supply's max thrust), thrust from speed per supply and
direction, and, with two or more supplies, leave-one-supply-out: fit without one interior
supply, predict it, also the inverse through the measured table.
The paper's lines are fitted to the same data for comparison. Pure numpy; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .bluerobotics_table import BenchTable
from ..models.esc_model import INPUT_LIMIT, EscBank, EscCurve, PwmMap
from .line_fits import ErrorFigures, errors
from .rig_data import RigDataError, csv_rows, number, read_text

KNOT_STEP = 1.0  # V between input knots (40 us of a standard ESC), chosen by leave-one-supply-out
# A thrust falling by more than this fraction of the max thrust toward full throttle is
# reported (the model is monotone; a bigger fall is a bad row, not noise).
MONOTONE_TOLERANCE = 0.01
INVERSE_POINTS = 200  # thrusts of the inverse check
THRUST_COLUMN = 'Force (Kg f)'
SPEED_COLUMN = 'RPM'


@dataclass(frozen=True)
class SupplyFit:
    table: BenchTable
    input_v: np.ndarray    # normalised input of each row
    thrust: ErrorFigures   # the model at this supply against the table
    speed_curve: dict      # direction -> ErrorFigures of thrust from the measured speed
    lines: ErrorFigures    # the paper's best two lines against the same table


@dataclass(frozen=True)
class HeldOut:
    """One supply predicted by the model fitted on the others (inside their range)."""

    supply: float
    source: str
    forward: ErrorFigures  # thrust at the measured inputs
    inverse: ErrorFigures  # thrust (through the measured table) at the model's inputs


@dataclass
class EscFit:
    curve: EscCurve
    pwm: PwmMap
    supplies: list[SupplyFit]
    held_out: list[HeldOut]
    warnings: list[str] = field(default_factory=list)

    @property
    def worst(self) -> ErrorFigures:
        return max((s.thrust for s in self.supplies), key=lambda e: e.max_percent)

    @property
    def worst_lines(self) -> ErrorFigures:
        return max((s.lines for s in self.supplies), key=lambda e: e.max_percent)


RIG_COLUMNS = ('voltage_V', 'thrust_N', 'shaft_speed_rad_s', 'current_A', 'supply_voltage_V')


def tables_from_rig_csv(path: str | Path, pwm: PwmMap = PwmMap()) -> list[BenchTable]:
    """An ESC rig CSV (the rig format's voltage_V as the normalised input, thrust_N,
    shaft_speed_rad_s signed, current_A, and a supply_voltage_V column) as one table per
    supply voltage, its inputs expressed as the PWM pulses of ``pwm``."""
    source = str(path)
    header, rows_of_file = csv_rows(read_text(path), source, RIG_COLUMNS)
    header = [h.strip() for h in header]
    missing = [c for c in RIG_COLUMNS if c not in header]
    if missing:
        raise RigDataError(source, f"missing column(s) {', '.join(missing)}; an ESC rig CSV "
                           f"has {', '.join(RIG_COLUMNS)}", line=1)
    index = [header.index(c) for c in RIG_COLUMNS]
    rows: dict[float, list] = {}
    for line, row in rows_of_file:
        values = [number(row[k], col, source, line) for col, k in zip(RIG_COLUMNS, index)]
        if abs(values[0]) > INPUT_LIMIT + 1e-9:
            raise RigDataError(source, f'{values[0]:g} V is outside the +-{INPUT_LIMIT:g} V '
                               'input', line=line, column='voltage_V')
        rows.setdefault(values[4], []).append((line, *values[:4]))
    if not rows:
        raise RigDataError(source, 'has a header but no data rows', line=2)
    tables = []
    for supply, points in sorted(rows.items()):
        data = np.array(points)
        order = np.argsort(data[:, 1], kind='stable')
        data = data[order]
        same = np.flatnonzero(np.diff(data[:, 1]) == 0.0)
        if same.size:
            k = int(same[0])
            raise RigDataError(source, f'input {data[k, 1]:g} V at {supply:g} V is given twice '
                               f'(lines {int(data[k, 0])} and {int(data[k + 1, 0])}): a '
                               'duplicated row? Keep one row per input and supply',
                               line=int(data[k + 1, 0]), column='voltage_V')
        tables.append(BenchTable(f'{source} ({supply:g} V)', float(supply),
                                 pwm.to_pwm(data[:, 1]), data[:, 3] * 60.0 / (2.0 * math.pi),
                                 np.abs(data[:, 4]), data[:, 2], data[:, 0].astype(int)))
    return tables


def bench_input(table: BenchTable, pwm: PwmMap) -> np.ndarray:
    return PwmMap.to_input(pwm, table.pwm_us)


def check_tables(tables: Sequence[BenchTable]) -> None:
    """One table per supply, no table twice; RigDataError names both files."""
    if not tables:
        raise RigDataError('<none>', 'no bench table given')
    for i, a in enumerate(tables):
        for b in tables[:i]:
            if a.supply_voltage == b.supply_voltage:
                same = (len(a.pwm_us) == len(b.pwm_us) and np.array_equal(a.pwm_us, b.pwm_us)
                        and np.array_equal(a.rpm, b.rpm)
                        and np.array_equal(a.thrust_n, b.thrust_n))
                what = 'holds the same rows as' if same else 'has the same supply as'
                raise RigDataError(a.source, f'{what} {b.source} ({a.supply_voltage:g} V): '
                                   'give one table per supply voltage', line=2,
                                   column='Voltage (V)')
            if len(a.thrust_n) == len(b.thrust_n) and np.array_equal(a.thrust_n, b.thrust_n) \
                    and np.array_equal(a.rpm, b.rpm):
                raise RigDataError(a.source, f'holds the same RPM and thrust rows as {b.source} '
                                   f'under another supply voltage ({a.supply_voltage:g} V, '
                                   f'{b.supply_voltage:g} V): the same run twice?')


def fit_esc(tables: Sequence[BenchTable], pwm: PwmMap = PwmMap(),
            knot_step: float = KNOT_STEP, held_out: bool = True) -> EscFit:
    """Identify the ESC model from bench tables (one per supply voltage)."""
    check_tables(tables)
    tables = sorted(tables, key=lambda t: t.supply_voltage)
    warnings: list[str] = []
    knots = _knots(knot_step)
    rows, inputs = [], []
    for table in tables:
        v = bench_input(table, pwm)
        _check_coverage(table, v)
        _warn_non_monotone(table, v, warnings)
        rows.append(_speed_row(v, table.speed_rad_s, knots))
        inputs.append(v)
    fwd, rev = (_thrust_curve(tables, sign) for sign in (1, -1))
    curve = EscCurve(np.array([t.supply_voltage for t in tables]), knots, np.array(rows),
                     fwd, rev)
    supplies = [_judge(curve, table, v) for table, v in zip(tables, inputs)]
    fit = EscFit(curve, pwm, supplies, [], warnings)
    if held_out:
        fit.held_out = leave_one_supply_out(tables, pwm, knot_step)
    return fit


def leave_one_supply_out(tables: Sequence[BenchTable], pwm: PwmMap = PwmMap(),
                         knot_step: float = KNOT_STEP) -> list[HeldOut]:
    """Each supply strictly inside the others' range, predicted by the fit on the others."""
    tables = sorted(tables, key=lambda t: t.supply_voltage)
    out = []
    for k in range(1, len(tables) - 1):
        table = tables[k]
        rest = fit_esc([t for j, t in enumerate(tables) if j != k], pwm, knot_step,
                       held_out=False).curve
        v = bench_input(table, pwm)
        bank = EscBank((rest,), np.array([table.supply_voltage]))
        top = _max_thrust(table)
        model = np.array([bank.thrust_at(np.array([x]))[0] for x in v])
        forward = errors(model, table.thrust_n, top)
        out.append(HeldOut(table.supply_voltage, table.source, forward,
                           inverse_check(bank, table, v)))
    return out


def inverse_check(bank: EscBank, table: BenchTable, v: np.ndarray,
                  points: int = INVERSE_POINTS) -> ErrorFigures:
    """Thrusts spread over the range both ways: the model's input for each, then the thrust
    the measured table gives at that input (linear between its rows)."""
    order = np.argsort(v)
    v_sorted, t_sorted = v[order], table.thrust_n[order]
    lo = max(float(t_sorted.min()), float(-bank.max_reverse_thrust[0]))
    hi = min(float(t_sorted.max()), float(bank.max_forward_thrust[0]))
    asked = np.linspace(lo, hi, points)
    inputs = np.array([bank.input_for(np.array([t]))[0] for t in asked])
    got = np.interp(inputs, v_sorted, t_sorted)
    return errors(got, asked, _max_thrust(table))


def _knots(step: float) -> np.ndarray:
    n = int(round(INPUT_LIMIT / step))
    if n < 2 or abs(n * step - INPUT_LIMIT) > 1e-9:
        raise ValueError(f'knot step {step:g} V must divide {INPUT_LIMIT:g} V at least twice')
    half = np.arange(1, n + 1) * step
    return np.concatenate([-half[::-1], [0.0], half])


def _max_thrust(table: BenchTable) -> float:
    return float(np.max(np.abs(table.thrust_n)))


def _check_coverage(table: BenchTable, v: np.ndarray) -> None:
    for sign, word in ((1, 'forward'), (-1, 'reverse')):
        if not np.any(np.abs(v - sign * INPUT_LIMIT) < 1e-6):
            raise RigDataError(table.source, f'the table does not reach full {word} throttle '
                               f'(input {sign * INPUT_LIMIT:+g} V, the PWM pulse set for the '
                               'bench ESC): the model would have to extrapolate',
                               column='PWM (µs)')
        if not np.any(np.sign(table.rpm[np.sign(v) == sign]) == sign):
            raise RigDataError(table.source, f'no {word} shaft speed: the {word} half of the '
                               'curve is missing', column=SPEED_COLUMN)


def _warn_non_monotone(table: BenchTable, v: np.ndarray, warnings: list[str]) -> None:
    tolerance = MONOTONE_TOLERANCE * _max_thrust(table)
    lines = table.lines if table.lines is not None else np.arange(len(v)) + 2
    for sign in (1, -1):
        side = np.flatnonzero(np.sign(v) == sign)
        side = side[np.argsort(sign * v[side])]  # outward from neutral
        magnitude = sign * table.thrust_n[side]
        running = np.maximum.accumulate(magnitude)
        drop = running - magnitude
        k = int(np.argmax(drop))
        if drop[k] > tolerance:
            peak = side[int(np.argmax(magnitude[:k + 1]))]
            warnings.append(
                f'{table.source}, line {lines[side[k]]}, column {THRUST_COLUMN}: thrust '
                f'{table.thrust_n[side[k]]:.2f} N is {drop[k]:.2f} N below the '
                f'{table.thrust_n[peak]:.2f} N at line {lines[peak]} with less throttle '
                f'(non-monotone by more than {100 * MONOTONE_TOLERANCE:g} % of max thrust): '
                'a bad row? The model is monotone and follows the speed')


def _isotonic(y: np.ndarray) -> np.ndarray:
    """Least-squares non-decreasing fit (pool adjacent violators)."""
    values, weights, sizes = [], [], []
    for x in y:
        values.append(float(x))
        weights.append(1.0)
        sizes.append(1)
        while len(values) > 1 and values[-2] > values[-1]:
            w = weights[-2] + weights[-1]
            values[-2] = (values[-2] * weights[-2] + values[-1] * weights[-1]) / w
            weights[-2], sizes[-2] = w, sizes[-2] + sizes[-1]
            del values[-1], weights[-1], sizes[-1]
    return np.repeat(values, sizes)


def _speed_row(v: np.ndarray, speed: np.ndarray, knots: np.ndarray) -> np.ndarray:
    order = np.argsort(v, kind='stable')
    vs, ws = v[order], _isotonic(speed[order])
    row = np.interp(knots, vs, ws)
    row[knots == 0.0] = 0.0
    row[knots > 0.0] = np.maximum(row[knots > 0.0], 0.0)
    row[knots < 0.0] = np.minimum(row[knots < 0.0], 0.0)
    return row


def _thrust_curve(tables: Sequence[BenchTable], sign: int) -> tuple[float, float]:
    w = np.concatenate([t.speed_rad_s for t in tables])
    thrust = np.concatenate([t.thrust_n for t in tables])
    use = np.sign(w) == sign
    a, y = np.abs(w[use]), sign * thrust[use]
    (c2, c3), *_ = np.linalg.lstsq(np.column_stack([a ** 2, a ** 3]), y, rcond=None)
    return float(c2), float(c3)


def _judge(curve: EscCurve, table: BenchTable, v: np.ndarray) -> SupplyFit:
    bank = EscBank((curve,), np.array([table.supply_voltage]))
    model = np.array([bank.thrust_at(np.array([x]))[0] for x in v])
    top = _max_thrust(table)
    speed_curve = {}
    for sign, d in ((1, 'forward'), (-1, 'reverse')):
        use = np.sign(table.rpm) == sign
        speed_curve[d] = errors(curve.thrust_of_speed(table.speed_rad_s[use]),
                                table.thrust_n[use], top)
    return SupplyFit(table, v, errors(model, table.thrust_n, top), speed_curve,
                     errors(paper_lines(v, table.thrust_n), table.thrust_n, top))


def paper_lines(v: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """The paper's model fitted to one supply's points: per direction the least-squares
    line through the points with thrust, zero inside its dead zone (what the lines model
    can do at best on this data)."""
    out = np.zeros_like(thrust)
    for sign in (1, -1):
        use = np.sign(thrust) == sign
        if use.sum() < 2:
            continue
        slope, intercept = np.polyfit(v[use], thrust[use], 1)
        side = np.sign(v) == sign
        line = intercept + slope * v[side]
        out[side] = np.where(sign * line > 0.0, line, 0.0)
    return out


def speed_curve_words(fit: EscFit) -> str:
    worst = max(((s.table.supply_voltage, d, e) for s in fit.supplies
                 for d, e in s.speed_curve.items()), key=lambda x: x[2].max_percent)
    return (f'thrust from shaft speed: worst {worst[2].max_n:.2f} N '
            f'({worst[2].max_percent:.1f} % of max thrust) at {worst[0]:g} V {worst[1]}')
