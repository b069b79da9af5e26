"""Reader of the Blue Robotics thruster bench-table format (T200/T500 performance data).

The vendor's table, one file per bench-supply voltage, as published (header with leading
spaces, UTF-8 with the micro sign)::

     PWM (µs), RPM, Current (A), Voltage (V), Power (W), Force (Kg f), Efficiency (g/W)
    1100,2662.12,13.6166666666667,10,136.166666666667,-2.30953926666667,16.9612512591547

RPM and current are unsigned; the shaft turns the way of PWM - neutral (1500 µs is stop,
below is reverse). Force is signed, in kgf. Power and efficiency are derived and not read.
The reader gives SI values with a signed speed; every problem is a RigDataError naming the
file, the line and the column. Pure Python + numpy; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .rig_data import RigDataError, csv_rows, number, read_text

KGF = 9.80665  # N per kgf (standard gravity)
# Column key -> header as the vendor writes it (compared without spaces, case or µ/u).
COLUMNS = {'pwm': 'PWM (µs)', 'rpm': 'RPM', 'current': 'Current (A)',
           'voltage': 'Voltage (V)', 'force': 'Force (Kg f)'}
OPTIONAL_COLUMNS = ('Power (W)', 'Efficiency (g/W)')
PWM_RANGE_US = (500.0, 2500.0)  # any hobby ESC pulse; outside, the column is not in µs
# The supply is a bench setting: readings inside a file may differ by this much (V).
SUPPLY_TOLERANCE_V = 0.05


@dataclass(frozen=True)
class BenchTable:
    """One bench table: a PWM sweep at one supply voltage, sorted by PWM, in SI units."""

    source: str
    supply_voltage: float  # V
    pwm_us: np.ndarray
    rpm: np.ndarray        # signed: sign of pwm - neutral
    current_a: np.ndarray  # supply current, A (unsigned, as measured)
    thrust_n: np.ndarray   # N, signed (reverse < 0)
    lines: np.ndarray | None = field(default=None, compare=False)  # file line of each point

    @property
    def speed_rad_s(self) -> np.ndarray:
        return self.rpm * (2.0 * math.pi / 60.0)


def _key(header_cell: str) -> str:
    return ''.join(header_cell.split()).lower().replace('µ', 'u').replace('μ', 'u')


_KEYS = {_key(name): col for col, name in COLUMNS.items()}
_OPTIONAL_KEYS = {_key(name) for name in OPTIONAL_COLUMNS}


def read_bluerobotics_table(path: str | Path, neutral_us: float = 1500.0) -> BenchTable:
    """Read one Blue Robotics bench table; RigDataError names file, line and column."""
    return parse_bluerobotics_table(read_text(path), str(path), neutral_us)


def parse_bluerobotics_table(text: str, source: str = '<table>',
                             neutral_us: float = 1500.0) -> BenchTable:
    """Parse the text of one bench table (see read_bluerobotics_table)."""
    if not math.isfinite(neutral_us) or not PWM_RANGE_US[0] < neutral_us < PWM_RANGE_US[1]:
        raise ValueError(f'neutral_us must be a pulse width in µs, got {neutral_us!r}')
    header, rows_of_file = csv_rows(text, source, list(COLUMNS.values()))
    index = _column_index(header, source)
    names = {col: header[pos].strip() for col, pos in index.items()}
    rows = [(line, *(number(row[index[col]], names[col], source, line) for col in COLUMNS))
            for line, row in rows_of_file]
    if not rows:
        raise RigDataError(source, 'has a header but no data rows', line=2)
    data = np.array(rows, dtype=float)
    lines, pwm, rpm, current, voltage, force = (data[:, k] for k in range(6))
    _check_values(source, names, lines.astype(int), pwm, rpm, current, voltage, neutral_us)
    order = np.argsort(pwm, kind='stable')
    _check_duplicates(source, names['pwm'], lines.astype(int)[order], pwm[order])
    side = np.sign(pwm - neutral_us)
    return BenchTable(source=source, supply_voltage=float(voltage[0]), pwm_us=pwm[order],
                      rpm=(np.abs(rpm) * side)[order], current_a=current[order],
                      thrust_n=(force * KGF)[order], lines=lines.astype(int)[order])


def _column_index(header: list[str], source: str) -> dict[str, int]:
    index: dict[str, int] = {}
    for pos, cell in enumerate(header, start=1):
        col = _KEYS.get(_key(cell))
        if col is None:
            continue
        if col in index:
            raise RigDataError(source, f"column '{cell.strip()}' appears twice", line=1,
                               column=f'{pos} ({cell.strip()})')
        index[col] = pos - 1
    missing = [COLUMNS[c] for c in COLUMNS if c not in index]
    if missing:
        unknown = [c.strip() for c in header if _key(c) not in _KEYS
                   and _key(c) not in _OPTIONAL_KEYS]
        found = f"; found {', '.join(repr(c) for c in unknown)}" if unknown else ''
        raise RigDataError(source, f"missing column(s) {', '.join(missing)}; a Blue Robotics "
                           f"table has {', '.join(COLUMNS.values())}{found}", line=1)
    return index


def _check_values(source: str, names: dict, lines: np.ndarray, pwm: np.ndarray,
                  rpm: np.ndarray, current: np.ndarray, voltage: np.ndarray,
                  neutral_us: float) -> None:
    def fail(k: int, col: str, problem: str):
        raise RigDataError(source, problem, line=int(lines[k]), column=names[col])

    for k in range(len(pwm)):
        if not PWM_RANGE_US[0] <= pwm[k] <= PWM_RANGE_US[1]:
            fail(k, 'pwm', f'{pwm[k]:g} is not an ESC pulse width in µs '
                 f'({PWM_RANGE_US[0]:g}..{PWM_RANGE_US[1]:g})')
        if voltage[k] <= 0.0:
            fail(k, 'voltage', f'supply voltage must be > 0 V, got {voltage[k]:g}')
        if abs(voltage[k] - voltage[0]) > SUPPLY_TOLERANCE_V:
            fail(k, 'voltage', f'supply voltage {voltage[k]:g} V differs from {voltage[0]:g} V '
                 f'(line {lines[0]}); one table is one supply voltage: put each supply in '
                 'its own file')
        if current[k] < 0.0:
            fail(k, 'current', f'{current[k]:g} A: the supply current is unsigned in this '
                 'format')
        side = np.sign(pwm[k] - neutral_us)
        if rpm[k] != 0.0 and side == 0.0:
            fail(k, 'rpm', f'RPM sign unknown: {rpm[k]:g} RPM at the neutral pulse '
                 f'{neutral_us:g} µs (the sign is that of PWM - neutral; is the neutral '
                 'pulse right?)')
        if rpm[k] < 0.0 and side > 0.0:
            fail(k, 'rpm', f'{rpm[k]:g} RPM above the neutral pulse: RPM is unsigned in '
                 'this format (its sign is that of PWM - neutral)')


def _check_duplicates(source: str, column: str, lines: np.ndarray, pwm: np.ndarray) -> None:
    same = np.flatnonzero(np.diff(pwm) == 0.0)
    if same.size:
        k = int(same[0])
        raise RigDataError(source, f'PWM {pwm[k]:g} µs is given twice (lines {lines[k]} and '
                           f'{lines[k + 1]}): a duplicated row or a repeated measurement; '
                           'keep one row per pulse width (average repeats)',
                           line=int(lines[k + 1]), column=column)
