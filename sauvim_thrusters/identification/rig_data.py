"""Rig data: the test-rig CSV format (paper Fig. 4-6 sweeps), read, validated and written.

A rig CSV holds one or more runs, each a voltage sweep at one amplifier setting:
columns ``run, gain_A_per_V, offset_bias_V, voltage_V, thrust_N, shaft_speed_rad_s,
current_A``; ``thrust_N`` is empty where the force sensor cannot read (below ~18 N).
Every problem is a RigDataError naming the file, the line and the column. Pure Python +
numpy; no rclpy.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..models import VOLTAGE_LIMIT

COLUMNS = ('run', 'gain_A_per_V', 'offset_bias_V', 'voltage_V', 'thrust_N',
           'shaft_speed_rad_s', 'current_A')
# Quantity prefix of each numeric column -> (column, unit), to recognise other units.
_QUANTITIES = (('offset_bias', 'offset_bias_V', 'V'),
               ('shaft_speed', 'shaft_speed_rad_s', 'rad/s'), ('gain', 'gain_A_per_V', 'A/V'),
               ('voltage', 'voltage_V', 'V'), ('thrust', 'thrust_N', 'N'),
               ('current', 'current_A', 'A'))
_NUMBER_WITH_UNIT = re.compile(r'^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*([^\d\s.+-].*?)\s*$')


class RigDataError(ValueError):
    """Bad rig data; names the file, the line (or lines) and the column."""

    def __init__(self, source: str, problem: str, line: int | None = None,
                 column: str | None = None, lines: tuple[int, int] | None = None):
        self.source, self.problem, self.line, self.column = source, problem, line, column
        self.lines = lines
        where = source
        if line is not None:
            where += f', line {line}'
        elif lines is not None:
            where += f', lines {lines[0]}-{lines[1]}'
        if column is not None:
            where += f', column {column}'
        super().__init__(f'{where}: {problem}')

    def to_dict(self) -> dict:
        return {'file': self.source, 'line': self.line,
                'lines': list(self.lines) if self.lines else None, 'column': self.column,
                'problem': self.problem}


@dataclass(frozen=True)
class RunData:
    """One sweep at one amplifier setting, in file order."""

    name: str
    source: str
    gain: float         # recorded amplifier gain setting, A/V
    offset_bias: float  # recorded offset bias setting, V
    lines: np.ndarray   # file line of each point
    voltage: np.ndarray
    thrust: np.ndarray  # NaN where the force sensor cannot read
    speed: np.ndarray
    current: np.ndarray
    label: str = ''     # unique name across files (set by label_runs)

    @property
    def title(self) -> str:
        return self.label or self.name

    @property
    def line_range(self) -> tuple[int, int]:
        return int(self.lines.min()), int(self.lines.max())


def read_text(path: str | Path) -> str:
    """A CSV file's text (UTF-8, a BOM allowed); RigDataError when it cannot be read."""
    try:
        return Path(path).read_text(encoding='utf-8-sig')
    except OSError as err:
        raise RigDataError(str(path), f'cannot read: {err.strerror or err}') from None
    except UnicodeDecodeError:
        raise RigDataError(str(path), 'is not a UTF-8 text CSV file') from None


def csv_rows(text: str, source: str, columns: Sequence[str]):
    """(header, rows): the header's cells, and an iterator of (line, cells) over the rows
    that are not blank, each with as many cells as the header; ``columns`` name the header
    in the error of an empty file."""
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None or not any(h.strip() for h in header):
        raise RigDataError(source, 'is empty; the first line must be the header '
                           + ', '.join(columns), line=1)

    def rows():
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            if len(row) != len(header):
                raise RigDataError(source, f'has {len(row)} cells but the header has '
                                   f'{len(header)}', line=reader.line_num)
            yield reader.line_num, row
    return header, rows()


def number(cell: str, column: str, source: str, line: int) -> float:
    """A finite number from a cell; RigDataError naming the cell otherwise."""
    text = cell.strip()
    if not text:
        raise RigDataError(source, 'empty cell', line=line, column=column)
    try:
        value = float(text)
    except ValueError:
        raise RigDataError(source, f"non-numeric cell '{text}'", line=line,
                           column=column) from None
    if not math.isfinite(value):
        raise RigDataError(source, f"'{text}' is not a finite number", line=line,
                           column=column)
    return value


def read_rig_csv(path: str | Path) -> list[RunData]:
    return parse_rig_csv(read_text(path), str(path))


def parse_rig_csv(text: str, source: str = '<csv>') -> list[RunData]:
    """Parse and validate rig CSV text; RigDataError names line and column of a problem."""
    header, rows_of_file = csv_rows(text, source, COLUMNS)
    header = [h.strip() for h in header]
    _check_header(header, source)
    index = {name: header.index(name) for name in COLUMNS}
    rows: dict[str, list] = {}
    settings: dict[str, tuple[float, float, int]] = {}
    seen: dict[tuple, int] = {}
    for line, row in rows_of_file:
        name = row[index['run']].strip()
        if not name:
            raise RigDataError(source, 'empty run name', line=line, column='run')
        values = {col: _cell(row[index[col]], col, source, line) for col in COLUMNS[1:]}
        v = values['voltage_V']
        if abs(v) > VOLTAGE_LIMIT + 1e-6:
            raise RigDataError(source, f'{v:g} V is outside the amplifier input range '
                               f'+/-{VOLTAGE_LIMIT:g} V (is the column in another unit?)',
                               line=line, column='voltage_V')
        if values['gain_A_per_V'] <= 0.0:
            raise RigDataError(source, f"gain must be > 0 A/V, got {values['gain_A_per_V']:g}",
                               line=line, column='gain_A_per_V')
        setting = (values['gain_A_per_V'], values['offset_bias_V'])
        if name not in settings:
            settings[name] = (*setting, line)
            rows[name] = []
        else:
            first = settings[name]
            for k, col in enumerate(('gain_A_per_V', 'offset_bias_V')):
                if setting[k] != first[k]:
                    raise RigDataError(
                        source, f"run '{name}' changes {col} from {first[k]:g} (line "
                        f'{first[2]}) to {setting[k]:g}; one run is one amplifier setting: '
                        'give the new setting its own run name', line=line, column=col)
        point = (v, values['thrust_N'], values['shaft_speed_rad_s'], values['current_A'])
        first = seen.setdefault((name, *(repr(x) for x in point)), line)
        if first != line:
            raise RigDataError(source, f"duplicated row: run '{name}' has this point already at "
                               f'line {first} (a copy and paste? a repeated measurement reads '
                               'differently); it would count twice and narrow every '
                               'confidence interval', line=line, column='voltage_V')
        rows[name].append((line, *point))
    if not rows:
        raise RigDataError(source, 'has a header but no data rows', line=2)
    runs = []
    for name, points in rows.items():
        data = np.array(points, dtype=float)
        runs.append(RunData(name=name, source=source, gain=settings[name][0],
                            offset_bias=settings[name][1], lines=data[:, 0].astype(int),
                            voltage=data[:, 1], thrust=data[:, 2], speed=data[:, 3],
                            current=data[:, 4]))
    return runs


def _check_header(header: list[str], source: str) -> None:
    for pos, name in enumerate(header, start=1):
        if name in COLUMNS:
            if header.count(name) > 1:
                raise RigDataError(source, f"column '{name}' appears twice", line=1,
                                   column=f'{pos} ({name})')
            continue
        for prefix, expected, unit in _QUANTITIES:
            if name.lower().startswith(prefix + '_') or name.lower() == prefix:
                raise RigDataError(
                    source, f"'{name}' gives {prefix.replace('_', ' ')} in another unit "
                    f'than the format: the column must be {expected} (in {unit}); mixed units '
                    'are not accepted, convert the column', line=1, column=f'{pos} ({name})')
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise RigDataError(source, f"missing column(s) {', '.join(missing)}; the header must "
                           f"have {', '.join(COLUMNS)}", line=1)


def _cell(cell: str, column: str, source: str, line: int) -> float:
    text = cell.strip()
    if not text:
        if column == 'thrust_N':
            return math.nan  # the force sensor's blind band
        raise RigDataError(source, 'empty cell (only thrust_N may be empty, where the force '
                           'sensor cannot read)', line=line, column=column)
    try:
        float(text)
    except ValueError:
        with_unit = _NUMBER_WITH_UNIT.match(text)
        if with_unit:
            raise RigDataError(source, f"mixed units: '{text}' carries the unit "
                               f"'{with_unit.group(3)}'; the column takes plain numbers in "
                               f'{_unit_of(column)}', line=line, column=column) from None
    return number(text, column, source, line)


def _unit_of(column: str) -> str:
    return next(unit for _, col, unit in _QUANTITIES if col == column)


def format_rig_csv(runs: Iterable[RunData]) -> str:
    """The rig CSV text of some runs (the format read_rig_csv reads)."""
    out = io.StringIO()
    out.write(','.join(COLUMNS) + '\n')
    for run in runs:
        for v, t, w, i in zip(run.voltage, run.thrust, run.speed, run.current):
            thrust = '' if math.isnan(t) else f'{t:.2f}'
            out.write(f'{run.name},{run.gain:.4f},{run.offset_bias:.3f},{v:.2f},{thrust},'
                      f'{w:.3f},{i:.3f}\n')
    return out.getvalue()


def label_runs(runs: Sequence[RunData]) -> list[RunData]:
    """Give each run a unique label: its name, or file stem:name when names repeat."""
    names = [r.name for r in runs]
    out = []
    for run in runs:
        label = run.name
        if names.count(run.name) > 1:
            label = f'{Path(run.source).stem}:{run.name}'
        out.append(dataclasses.replace(run, label=label))
    labels = [r.label for r in out]
    if len(set(labels)) != len(labels):
        dup = next(label for label in labels if labels.count(label) > 1)
        raise RigDataError(out[labels.index(dup)].source,
                           f"run '{dup}' is given twice (the same file twice?)")
    for i, run in enumerate(out):
        for other in out[:i]:
            if len(run.voltage) == len(other.voltage) and all(
                    np.array_equal(getattr(run, a), getattr(other, a), equal_nan=True)
                    for a in ('voltage', 'thrust', 'speed', 'current')):
                first, last = run.line_range
                raise RigDataError(run.source, f"run '{run.label}' holds the same points as "
                                   f"run '{other.label}' ({other.source}, lines "
                                   f'{other.line_range[0]}-{other.line_range[1]}): the same '
                                   'sweep under two names would make the runs agree by '
                                   'construction', lines=(first, last))
    return out
