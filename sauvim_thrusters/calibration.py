"""Thruster identification and amplifier tuning from test-rig sweeps (paper Fig. 4-6).

A rig CSV holds one or more runs, each a voltage sweep at one amplifier setting:
columns ``run, gain_A_per_V, offset_bias_V, voltage_V, thrust_N, shaft_speed_rad_s,
current_A``; ``thrust_N`` is empty where the force sensor cannot read (below ~18 N).

Per run and direction the fit gives the thrust-voltage line of the linear region
(slope, zero-thrust voltage, maximum thrust), with the points on the current limit
detected from the current and left out. Two estimates of each line are made:

* the *direct* line, thrust readings against voltage, as in the paper's Fig. 5;
* the line through the shaft speed: at steady state w|w| is linear in the voltage past
  the dead zone, and thrust is k w|w| (Fig. 6), so the thrust line is k times the w|w|
  line. The Hall speed is measured everywhere, also inside the force sensor's blind
  band, and is far less noisy, so this is the run's line; the direct line checks it.

Physics (see simulation.py): i = clip(G (v + b), +-I_limit), T = r (i -+ i_f), so the
forward and reverse lines cross zero at v_f = i_f/G - b and v_r = -i_f/G - b: dead zone
(v_f - v_r)/2, offset bias -(v_f + v_r)/2. k, r and i_f do not depend on the amplifier
setting, so all runs are pooled into one ThrusterModel (G from each run's current); the
config and the tuning are that model at an amplifier setting. Pure numpy; no rclpy.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .config import THRUSTER_PARAMS, VOLTAGE_LIMIT, SystemConfig
from .thruster_model import ThrusterModels

COLUMNS = ('run', 'gain_A_per_V', 'offset_bias_V', 'voltage_V', 'thrust_N',
           'shaft_speed_rad_s', 'current_A')
# Quantity prefix of each numeric column -> (column, unit), to recognise other units.
_QUANTITIES = (('offset_bias', 'offset_bias_V', 'V'),
               ('shaft_speed', 'shaft_speed_rad_s', 'rad/s'), ('gain', 'gain_A_per_V', 'A/V'),
               ('voltage', 'voltage_V', 'V'), ('thrust', 'thrust_N', 'N'),
               ('current', 'current_A', 'A'))
_NUMBER_WITH_UNIT = re.compile(r'^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*([^\d\s.+-].*?)\s*$')

DIRECTIONS = ('forward', 'reverse')
MIN_POINTS = 2        # a line needs two points
RELIABLE_POINTS = 5   # below this a fit is reported with a warning and its confidence
CURVE_TOLERANCE = 0.05  # Fig. 6: runs agree on k within this fraction (or 3 sigma)
LIMIT_REACH_TOLERANCE = 0.05  # V: a run whose limit voltage is this close to 10 V reaches it

# The thruster fields the fit identifies, in config/sauvim.yaml order.
MODEL_FIELDS = tuple(s.name for s in THRUSTER_PARAMS if s.name in (
    'max_forward_thrust', 'max_reverse_thrust', 'forward_slope', 'reverse_slope',
    'forward_deadzone', 'reverse_deadzone', 'voltage_offset', 'forward_thrust_coeff',
    'reverse_thrust_coeff'))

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


# --------------------------------------------------------------------------- CSV


def read_rig_csv(path: str | Path) -> list[RunData]:
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8-sig')
    except OSError as err:
        raise RigDataError(source, f'cannot read: {err.strerror or err}') from None
    except UnicodeDecodeError:
        raise RigDataError(source, 'is not a UTF-8 text CSV file') from None
    return parse_rig_csv(text, source)


def parse_rig_csv(text: str, source: str = '<csv>') -> list[RunData]:
    """Parse and validate rig CSV text; RigDataError names line and column of a problem."""
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None or not any(h.strip() for h in header):
        raise RigDataError(source, 'is empty; the first line must be the header '
                           + ', '.join(COLUMNS), line=1)
    header = [h.strip() for h in header]
    _check_header(header, source)
    index = {name: header.index(name) for name in COLUMNS}
    rows: dict[str, list] = {}
    settings: dict[str, tuple[float, float, int]] = {}
    for row in reader:
        line = reader.line_num
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise RigDataError(source, f'has {len(row)} cells but the header has '
                               f'{len(header)}', line=line)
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
        rows[name].append((line, v, values['thrust_N'], values['shaft_speed_rad_s'],
                           values['current_A']))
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
        value = float(text)
    except ValueError:
        with_unit = _NUMBER_WITH_UNIT.match(text)
        if with_unit:
            raise RigDataError(source, f"mixed units: '{text}' carries the unit "
                               f"'{with_unit.group(3)}'; the column takes plain numbers in "
                               f'{_unit_of(column)}', line=line, column=column) from None
        raise RigDataError(source, f"non-numeric cell '{text}'", line=line,
                           column=column) from None
    if not math.isfinite(value):
        raise RigDataError(source, f"'{text}' is not a finite number", line=line,
                           column=column)
    return value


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
    return out


# --------------------------------------------------------------------------- statistics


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


def fit_amplifier(voltage: np.ndarray, current: np.ndarray) -> AmplifierFit:
    """Clipped-line fit of the current: choose how many points at each end of the sweep
    sit on a level (the current limit) by the Bayesian information criterion; a level
    needs two points, so one point exactly at the corner stays on the line."""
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
    limited_sorted = np.zeros(n, bool)
    limited_sorted[:k_lo] = True
    limited_sorted[n - k_hi:] = True
    on_limit = np.zeros(n, bool)
    on_limit[order] = limited_sorted
    line = fit_line(v[k_lo:n - k_hi], i[k_lo:n - k_hi])
    return AmplifierFit(line, on_limit, i[n - k_hi:], i[:k_lo])


# --------------------------------------------------------------------------- fit results


@dataclass(frozen=True)
class Estimate:
    value: float
    se: float  # standard error; NaN when unknown
    dof: int   # degrees of freedom behind se

    @property
    def ci95(self) -> float:
        return _ci(self.se, self.dof)


@dataclass(frozen=True)
class ThrustLine:
    """T = slope (v - zero_voltage) past the dead zone in one direction, up to end_voltage
    (the current limit or the +-10 V input bound). Slopes are positive both ways."""

    direction: str
    slope: Estimate
    zero_voltage: Estimate
    end_voltage: float

    @property
    def sign(self) -> int:
        return 1 if self.direction == 'forward' else -1

    @property
    def max_thrust(self) -> float:
        return max(self.sign * (self.end_voltage - self.zero_voltage.value), 0.0) * \
            self.slope.value

    @property
    def max_thrust_se(self) -> float:
        span = self.sign * (self.end_voltage - self.zero_voltage.value)
        return math.hypot(span * self.slope.se, self.slope.value * self.zero_voltage.se)

    def voltage(self, thrust) -> np.ndarray:
        """Input voltage for a (signed) thrust of this direction."""
        return self.zero_voltage.value + np.asarray(thrust, float) / self.slope.value

    def voltage_se(self, thrust) -> np.ndarray:
        t = np.asarray(thrust, float) / self.slope.value
        return np.sqrt(self.zero_voltage.se ** 2 + (t * self.slope.se / self.slope.value) ** 2)


@dataclass(frozen=True)
class DirectionFit:
    """One direction of one run. The line through the shaft speed (w|w| against voltage,
    times k) is the run's line; the direct thrust-voltage line checks it."""

    direction: str
    speed_line: LineFit        # w|w| against voltage, dead zone and current limit left out
    k: Estimate                # thrust coefficient of this direction, all runs
    direct: LineFit | None     # thrust against voltage; None with too few readings
    curve: ProportionalFit | None  # this run's own thrust against w|w| (the Fig. 6 check)
    speed_points: tuple[int, ...]   # file lines used by the speed line
    thrust_points: tuple[int, ...]  # file lines used by the direct line
    end_voltage: float
    measured_max_thrust: float  # largest |thrust| reading, NaN if none

    @property
    def line(self) -> ThrustLine:
        c = self.speed_line
        slope = self.k.value * c.slope
        rel = math.hypot(self.k.se / self.k.value, c.slope_se / c.slope)
        return ThrustLine(self.direction, Estimate(slope, slope * rel, c.dof),
                          Estimate(c.root, c.root_se, c.dof), self.end_voltage)


@dataclass(frozen=True)
class RunFit:
    run: RunData
    amplifier: AmplifierFit
    forward: DirectionFit
    reverse: DirectionFit

    def direction(self, name: str) -> DirectionFit:
        return self.forward if name == 'forward' else self.reverse

    @property
    def _zero_se(self) -> float:
        return math.hypot(self.forward.speed_line.root_se, self.reverse.speed_line.root_se) / 2

    @property
    def _dof(self) -> int:
        return min(self.forward.speed_line.dof, self.reverse.speed_line.dof)

    @property
    def deadzone(self) -> Estimate:
        """Half the distance between the zero-thrust voltages."""
        v_f, v_r = self.forward.speed_line.root, self.reverse.speed_line.root
        return Estimate((v_f - v_r) / 2.0, self._zero_se, self._dof)

    @property
    def curve_shift(self) -> Estimate:
        """The paper's offset bias: how far the curve sits left of the origin."""
        v_f, v_r = self.forward.speed_line.root, self.reverse.speed_line.root
        return Estimate(-(v_f + v_r) / 2.0, self._zero_se, self._dof)

    @property
    def amplifier_bias(self) -> Estimate:
        """The amplifier's input offset b seen in the current, i = G (v + b)."""
        line = self.amplifier.line
        j = np.array([1.0 / line.slope, -line.intercept / line.slope ** 2])
        se = math.sqrt(max(j @ line.cov @ j, 0.0)) if line.dof > 0 else math.nan
        return Estimate(self.amplifier.bias, se, line.dof)

    @property
    def biases_agree(self) -> bool:
        shift, amp = self.curve_shift, self.amplifier_bias
        return abs(shift.value - amp.value) <= 3.0 * math.hypot(shift.se, amp.se)

    @property
    def offset_bias(self) -> Estimate:
        """The curve's shift, averaged with the current's offset when the two agree (they
        differ with asymmetric friction or a current-sensor zero offset)."""
        shift, amp = self.curve_shift, self.amplifier_bias
        if not (self.biases_agree and shift.se > 0 and amp.se > 0):
            return shift
        w_s, w_a = 1.0 / shift.se ** 2, 1.0 / amp.se ** 2
        return Estimate((w_s * shift.value + w_a * amp.value) / (w_s + w_a),
                        1.0 / math.sqrt(w_s + w_a), min(shift.dof, amp.dof))

    @property
    def gain(self) -> float:
        return self.amplifier.gain

    @property
    def friction_current(self) -> Estimate:
        dz = self.deadzone
        return Estimate(dz.value * self.gain, dz.se * self.gain, dz.dof)

    def speed_per_amp(self, direction: str) -> Estimate:
        """Slope of w|w| against the net current: (speed line slope) / G."""
        c = self.direction(direction).speed_line
        return Estimate(c.slope / self.gain, c.slope_se / self.gain, c.dof)


@dataclass(frozen=True)
class ThrusterModel:
    """What all runs share (the physics does not depend on the amplifier setting):
    T = k w|w| (Fig. 6), thrust r per amp of net current, friction current i_f and the
    current limit. At gain G and bias b the lines are slope r G, zero at +-i_f/G - b."""

    coeff: dict               # direction -> ProportionalFit of all runs (k)
    curve_spread: dict        # direction -> largest relative k difference between runs
    one_curve: bool
    curve_tolerance: float
    thrust_per_amp: dict      # direction -> Estimate, N/A
    friction_current: Estimate
    current_limit: Estimate | None
    limit_points: int

    def k(self, direction: str) -> Estimate:
        fit = self.coeff[direction]
        return Estimate(fit.k, fit.se, fit.n - 1)

    def lines(self, gain: float, bias: Estimate, end: dict) -> dict:
        """The model's thrust lines at an amplifier setting; ``end`` maps direction to the
        voltage where the input range ends."""
        f = self.friction_current
        dz = Estimate(f.value / gain, f.se / gain, f.dof)
        out = {}
        for d, sign in (('forward', 1), ('reverse', -1)):
            r = self.thrust_per_amp[d]
            zero = Estimate(sign * dz.value - bias.value, math.hypot(dz.se, bias.se),
                            min(dz.dof, bias.dof))
            out[d] = ThrustLine(d, Estimate(r.value * gain, r.se * gain, r.dof), zero, end[d])
        return out

    def lines_for(self, fit: RunFit) -> dict:
        return self.lines(fit.gain, fit.offset_bias,
                          {d: fit.direction(d).end_voltage for d in DIRECTIONS})


@dataclass(frozen=True)
class Tuning:
    """The paper's last step: the current limit at +-10 V and the offset bias removed."""

    gain: float | None            # A/V; None when no run shows the current limit
    offset_corrections: dict      # run label -> V to add to that run's offset bias
    expected: dict | None         # direction -> ThrustLine after tuning

    @property
    def deadzone(self) -> float | None:
        if self.expected is None:
            return None
        return (self.expected['forward'].zero_voltage.value
                - self.expected['reverse'].zero_voltage.value) / 2.0


@dataclass
class Calibration:
    runs: list[RunFit]
    model: ThrusterModel
    warnings: list[str] = field(default_factory=list)

    def run(self, label: str) -> RunFit:
        for fit in self.runs:
            if fit.run.title == label:
                return fit
        raise KeyError(label)

    def default_run(self) -> RunFit | None:
        """The run for the config: 'tuned' if there is one, else the only run."""
        tuned = [f for f in self.runs if f.run.name == 'tuned']
        if len(tuned) == 1:
            return tuned[0]
        return self.runs[0] if len(self.runs) == 1 else None

    @property
    def tuning(self) -> Tuning:
        corrections = {f.run.title: -f.offset_bias.value for f in self.runs}
        limit = self.model.current_limit
        if limit is None:
            return Tuning(None, corrections, None)
        gain = limit.value / VOLTAGE_LIMIT
        expected = self.model.lines(gain, Estimate(0.0, 0.0, 1_000_000),
                                    {'forward': VOLTAGE_LIMIT, 'reverse': -VOLTAGE_LIMIT})
        return Tuning(gain, corrections, expected)


# --------------------------------------------------------------------------- fitting


def calibrate(runs: Sequence[RunData], curve_tolerance: float = CURVE_TOLERANCE) -> Calibration:
    """Fit every run and the shared model; RigDataError when a direction cannot be fitted."""
    runs = label_runs(runs)
    warnings: list[str] = []
    amplifiers = [_fit_amplifier_checked(run, warnings) for run in runs]
    current_limit, limit_points = _current_limit(amplifiers)
    coeff = {d: _pooled_curve(runs, d) for d in DIRECTIONS}
    fits = []
    for run, amp in zip(runs, amplifiers):
        directions = {d: _fit_direction(run, amp, d, coeff[d], current_limit, warnings)
                      for d in DIRECTIONS}
        fit = RunFit(run, amp, directions['forward'], directions['reverse'])
        if fit.deadzone.value < 0.0:
            warnings.append(f'{_where(run)}: the forward and reverse lines overlap (dead zone '
                            f'{fit.deadzone.value:.3g} V); the data show no dead zone')
        if not fit.biases_agree and abs(fit.curve_shift.value - fit.amplifier_bias.value) > 0.02:
            warnings.append(
                f'{_where(run)}: the curve is shifted {fit.curve_shift.value:+.3f} V but the '
                f'current shows an input offset of {fit.amplifier_bias.value:+.3f} V: '
                'asymmetric friction or a current-sensor zero offset? The offset bias is the '
                "curve's shift")
        fits.append(fit)
    spread, one_curve = _curve_check(fits, coeff, curve_tolerance)
    if not one_curve:
        warnings.append('thrust against w|w| differs between runs by more than '
                        f'{100 * curve_tolerance:g} % and beyond the noise ('
                        + ', '.join(f'{d} {100 * s:.1f} %' for d, s in spread.items()
                                    if s is not None)
                        + '); the amplifier setting should not change this curve')
    if current_limit is None:
        warnings.append('no run reaches the current limit, so neither the limit nor the '
                        'recommended gain is known: sweep again at a higher gain')
    model = ThrusterModel(coeff, spread, one_curve, curve_tolerance,
                          {d: _pooled_thrust_per_amp(fits, coeff[d], d) for d in DIRECTIONS},
                          _pooled_friction(fits), current_limit, limit_points)
    _check_shared_model(fits, model, warnings)
    return Calibration(fits, model, warnings)


def _where(run: RunData) -> str:
    first, last = run.line_range
    return f"{run.source} (run '{run.title}', lines {first}-{last})"


def _wabs(speed: np.ndarray) -> np.ndarray:
    return speed * np.abs(speed)


def _thrust_readings(run: RunData, sign: int) -> np.ndarray:
    return ~np.isnan(run.thrust) & (np.sign(run.thrust) == sign)


def _fit_amplifier_checked(run: RunData, warnings: list[str]) -> AmplifierFit:
    if len(run.voltage) < 3 or np.ptp(run.voltage) == 0.0:
        raise RigDataError(run.source, f"run '{run.title}' needs at least 3 different voltages",
                           lines=run.line_range, column='voltage_V')
    amp = fit_amplifier(run.voltage, run.current)
    if not amp.gain > 0.0:
        raise RigDataError(run.source, f"run '{run.title}': the current does not rise with the "
                           'voltage; check the wiring and the sign of the current',
                           lines=run.line_range, column='current_A')
    if abs(amp.gain - run.gain) > 0.05 * run.gain:
        warnings.append(f'{_where(run)}: the current rises {amp.gain:.4g} A/V but the recorded '
                        f'gain is {run.gain:.4g} A/V; the fit uses the measured gain')
    return amp


def _current_limit(amplifiers: list[AmplifierFit]) -> tuple[Estimate | None, int]:
    plateau = np.abs(np.concatenate([np.concatenate([a.forward_plateau, a.reverse_plateau])
                                     for a in amplifiers]))
    if len(plateau) == 0:
        return None, 0
    se = float(plateau.std(ddof=1) / math.sqrt(len(plateau))) if len(plateau) > 1 else math.nan
    return Estimate(float(plateau.mean()), se, len(plateau) - 1), len(plateau)


def _pooled_curve(runs: Sequence[RunData], direction: str) -> ProportionalFit:
    sign = 1 if direction == 'forward' else -1
    x, y = [], []
    for run in runs:
        readings = _thrust_readings(run, sign) & (np.sign(run.speed) == sign)
        x.append(_wabs(run.speed[readings]))
        y.append(run.thrust[readings])
    x, y = np.concatenate(x), np.concatenate(y)
    if len(x) < MIN_POINTS:
        sources = ', '.join(dict.fromkeys(r.source for r in runs))
        raise RigDataError(sources, f'only {len(x)} {direction} thrust reading(s) with the shaft '
                           f'turning {direction} in all runs; the {direction} thrust '
                           f'coefficient needs at least {MIN_POINTS}', column='thrust_N')
    return fit_proportional(x, y)


def _fit_direction(run: RunData, amp: AmplifierFit, direction: str, coeff: ProportionalFit,
                   current_limit: Estimate | None, warnings: list[str]) -> DirectionFit:
    sign = 1 if direction == 'forward' else -1
    moving = _moving_region(run, amp.on_limit, sign)
    if moving.sum() < MIN_POINTS:
        raise RigDataError(run.source, f"run '{run.title}': only {int(moving.sum())} {direction} "
                           'point(s) turn the shaft off the current limit; the '
                           f'{direction} line needs at least {MIN_POINTS}',
                           lines=run.line_range, column='shaft_speed_rad_s')
    w = run.speed[moving]
    # The speed noise is about constant, so sigma(w|w|) ~ 2 |w| sigma_w: weight by 1/w^2.
    speed_line = fit_line(run.voltage[moving], _wabs(w), weights=1.0 / w ** 2)
    if not speed_line.slope > 0.0:
        raise RigDataError(run.source, f"run '{run.title}': the {direction} shaft speed does "
                           'not grow with the voltage', lines=run.line_range,
                           column='shaft_speed_rad_s')
    readings = _thrust_readings(run, sign) & ~amp.on_limit
    # Thrust rises with the voltage both ways, so both directions' slopes come out positive.
    direct = (fit_line(run.voltage[readings], run.thrust[readings])
              if readings.sum() >= MIN_POINTS else None)
    end = sign * VOLTAGE_LIMIT
    if current_limit is not None:
        v_limit = amp.limit_voltage(current_limit.value, sign)
        end = min(end, v_limit) if sign > 0 else max(end, v_limit)
    all_readings = _thrust_readings(run, sign)
    own = all_readings & (np.sign(run.speed) == sign)
    fit = DirectionFit(
        direction, speed_line, Estimate(coeff.k, coeff.se, coeff.n - 1), direct,
        fit_proportional(_wabs(run.speed[own]), run.thrust[own]) if own.any() else None,
        tuple(int(x) for x in run.lines[moving]), tuple(int(x) for x in run.lines[readings]),
        end, float(np.max(np.abs(run.thrust[all_readings]))) if all_readings.any()
        else math.nan)
    _warn_unreliable(run, fit, warnings)
    return fit


def _moving_region(run: RunData, on_limit: np.ndarray, sign: int) -> np.ndarray:
    """The points of one direction past the dead zone: from the end of the sweep inwards
    while the shaft turns that way (a stopped or backwards shaft ends the region); points on
    the current limit are skipped but do not end it."""
    order = np.argsort(run.voltage * sign, kind='stable')[::-1]
    keep = np.zeros(len(run.voltage), bool)
    for idx in order:
        if np.sign(run.speed[idx]) != sign:
            break
        keep[idx] = not on_limit[idx]
    return keep


def _ci(se: float, dof: int) -> float:
    return t975(dof) * se if dof > 0 and math.isfinite(se) else math.nan


def _confidence(slope: Estimate, zero: Estimate) -> str:
    if slope.dof < 1:
        return 'confidence unknown: a line through 2 points has no residual to judge it by'
    return (f'slope {slope.value:.4g} +- {slope.ci95:.2g} N/V, zero thrust at '
            f'{zero.value:+.3f} +- {zero.ci95:.2g} V (95 % confidence)')


def _warn_unreliable(run: RunData, fit: DirectionFit, warnings: list[str]) -> None:
    d = fit.direction
    line = fit.line
    if fit.speed_line.n < RELIABLE_POINTS:
        warnings.append(f'{_where(run)}: only {fit.speed_line.n} {d} points past the dead '
                        f'zone (a reliable line needs {RELIABLE_POINTS}); '
                        + _confidence(line.slope, line.zero_voltage))
    direct = fit.direct
    if direct is None:
        warnings.append(f'{_where(run)}: {len(fit.thrust_points)} {d} thrust reading(s) off '
                        'the current limit, too few for the direct thrust-voltage check')
        return
    if direct.n < RELIABLE_POINTS:
        warnings.append(
            f'{_where(run)}: only {direct.n} {d} thrust readings for the direct thrust-voltage '
            f'check (a reliable line needs {RELIABLE_POINTS}); ' + _confidence(
                Estimate(direct.slope, direct.slope_se, direct.dof),
                Estimate(direct.root, direct.root_se, direct.dof)))
    if direct.dof > 0 and line.slope.dof > 0:
        diff = direct.slope - line.slope.value
        if abs(diff) > 3 * math.hypot(direct.slope_se, line.slope.se) and \
                abs(diff) > 0.03 * line.slope.value:
            warnings.append(f'{_where(run)}: the {d} thrust readings give {direct.slope:.4g} '
                            f'N/V but the shaft speeds {line.slope.value:.4g} N/V: was the rotor '
                            'at steady state at every point?')


def _weighted(values: Sequence[Estimate]) -> Estimate:
    """Inverse-variance mean (plain mean when an error is unknown)."""
    v = np.array([e.value for e in values])
    se = np.array([e.se for e in values])
    dof = sum(max(e.dof, 0) for e in values)
    if np.all(np.isfinite(se)) and np.all(se > 0):
        w = 1.0 / se ** 2
        return Estimate(float(w @ v / w.sum()), float(1.0 / math.sqrt(w.sum())), dof)
    spread = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return Estimate(float(v.mean()), spread, len(v) - 1)


def _pooled_friction(fits: list[RunFit]) -> Estimate:
    return _weighted([f.friction_current for f in fits])


def _pooled_thrust_per_amp(fits: list[RunFit], coeff: ProportionalFit, d: str) -> Estimate:
    # r = k * (w|w| per amp); k's error is shared by every run, so it is added once.
    c = _weighted([f.speed_per_amp(d) for f in fits])
    r = coeff.k * c.value
    return Estimate(r, abs(r) * math.hypot(coeff.se / coeff.k, c.se / c.value), c.dof)


def _check_shared_model(fits: list[RunFit], model: ThrusterModel, warnings: list[str]) -> None:
    """Every run should fit the shared friction and thrust per amp (within the noise)."""
    if len(fits) < 2:
        return
    checks = [('friction current', 'A', model.friction_current, lambda f: f.friction_current)]
    for d in DIRECTIONS:
        k = model.coeff[d].k
        checks.append((f'{d} thrust per amp', 'N/A', model.thrust_per_amp[d],
                       lambda f, d=d, k=k: Estimate(k * f.speed_per_amp(d).value,
                                                    k * f.speed_per_amp(d).se, 1)))
    for what, unit, pooled, of_run in checks:
        for fit in fits:
            e = of_run(fit)
            if abs(e.value - pooled.value) > max(0.05 * abs(pooled.value), 3 * e.se):
                warnings.append(f'{_where(fit.run)}: {what} {e.value:.4g} {unit} against '
                                f'{pooled.value:.4g} {unit} over all runs: the runs do not share '
                                'one amplifier and thruster model')


def _curve_check(fits: list[RunFit], coeff: dict, tolerance: float) -> tuple[dict, bool]:
    spread = {}
    consistent = True
    for d in DIRECTIONS:
        k = coeff[d].k
        per_run = [f.direction(d).curve for f in fits]
        per_run = [c for c in per_run if c is not None and c.n >= 2]
        ks = [c.k for c in per_run]
        spread[d] = (max(ks) - min(ks)) / abs(k) if len(ks) >= 2 else None
        for c in per_run:
            if abs(c.k - k) > max(tolerance * abs(k), 3 * c.se):
                consistent = False
    return spread, consistent


# --------------------------------------------------------------------------- config output


@dataclass(frozen=True)
class ConfigModel:
    """The config fields of one run's amplifier setting (from the shared model)."""

    run: str
    fields: dict        # MODEL_FIELDS -> rounded value
    uncertainty: dict   # MODEL_FIELDS -> 95 % half-width (NaN when unknown)
    lines: dict         # direction -> ThrustLine the fields encode


def _round(x: float, digits: int = 6) -> float:
    """``digits`` significant digits, as a float."""
    return float(np.format_float_positional(x, precision=digits, unique=False,
                                            fractional=False))


def config_model(cal: Calibration, fit: RunFit) -> ConfigModel:
    """The thruster fields (thrusters.<name>.*) for the amplifier setting of ``fit``.

    The shared model at this run's gain and bias: slope r G, dead zone i_f / G, voltage
    offset -b (so the config's lines cross zero where the model's do). The maximum thrusts
    are what the rounded lines give where the input range ends, rounded down, so the
    config's check (at most 10 V) holds."""
    lines = cal.model.lines_for(fit)
    f, r = lines['forward'], lines['reverse']
    # Volts to 0.1 mV: far below their confidence, and no noise digits in the config.
    dz = round((f.zero_voltage.value - r.zero_voltage.value) / 2.0, 4)
    offset = round((f.zero_voltage.value + r.zero_voltage.value) / 2.0, 4) + 0.0
    s_f, s_r = _round(f.slope.value), _round(r.slope.value)
    max_f = s_f * max(f.end_voltage - (dz + offset), 0.0)
    max_r = s_r * max((offset - dz) - r.end_voltage, 0.0)
    k_f, k_r = cal.model.k('forward'), cal.model.k('reverse')
    dz_ci = Estimate(0.0, cal.model.friction_current.se / fit.gain,
                     cal.model.friction_current.dof).ci95
    values = {
        'max_forward_thrust': (math.floor(10.0 * max_f + 1e-9) / 10.0,
                               _ci(f.max_thrust_se, f.slope.dof)),
        'max_reverse_thrust': (math.floor(10.0 * max_r + 1e-9) / 10.0,
                               _ci(r.max_thrust_se, r.slope.dof)),
        'forward_slope': (s_f, f.slope.ci95), 'reverse_slope': (s_r, r.slope.ci95),
        'forward_deadzone': (dz, dz_ci), 'reverse_deadzone': (dz, dz_ci),
        'voltage_offset': (offset, fit.offset_bias.ci95),
        'forward_thrust_coeff': (_round(k_f.value), k_f.ci95),
        'reverse_thrust_coeff': (_round(k_r.value), k_r.ci95),
    }
    return ConfigModel(fit.run.title, {n: values[n][0] for n in MODEL_FIELDS},
                       {n: values[n][1] for n in MODEL_FIELDS}, lines)


def _yaml_number(x: float) -> str:
    # Always with a decimal point and no exponent: ROS reads it as a double, PyYAML too.
    return np.format_float_positional(float(x), trim='0')


def snippet_yaml(name: str, model: ConfigModel, provenance: Sequence[str] = ()) -> str:
    """A ROS 2 params file with the thruster's model fields, in config/sauvim.yaml's layout;
    give it after the main config (a second --params-file) or merge it into a copy."""
    out = [f'# {line}' for line in provenance]
    out += ['/**:', '  ros__parameters:', '    thrusters:', f'      {name}:']
    for key in MODEL_FIELDS:
        ci = model.uncertainty[key]
        note = f'  # +- {ci:.2g} (95 %)' if math.isfinite(ci) else ''
        out.append(f'        {key}: {_yaml_number(model.fields[key])}{note}')
    return '\n'.join(out) + '\n'


def snippet_parameters(name: str, model: ConfigModel) -> dict:
    """The snippet as flat parameters (thrusters.<name>.<field> -> value)."""
    return {f'thrusters.{name}.{key}': value for key, value in model.fields.items()}


# --------------------------------------------------------------------------- report


def _num(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _est(e: Estimate | None) -> dict | None:
    if e is None:
        return None
    return {'value': _num(e.value), 'se': _num(e.se), 'ci95': _num(e.ci95)}


def _line_dict(line: LineFit | None) -> dict | None:
    if line is None:
        return None
    return {'slope': _num(line.slope), 'slope_se': _num(line.slope_se),
            'zero_voltage': _num(line.root), 'zero_voltage_se': _num(line.root_se),
            'points': line.n, 'r2': _num(line.r2), 'rms_residual': _num(line.rms)}


def _proportional_dict(fit: ProportionalFit | None) -> dict | None:
    if fit is None:
        return None
    return {'k': _num(fit.k), 'se': _num(fit.se), 'ci95': _num(_ci(fit.se, fit.n - 1)),
            'points': fit.n, 'r2': _num(fit.r2), 'rms_residual': _num(fit.rms),
            'max_abs_residual': _num(fit.max_abs_residual)}


def _thrust_line_dict(line: ThrustLine) -> dict:
    return {'slope': _est(line.slope), 'zero_voltage': _est(line.zero_voltage),
            'end_voltage': _num(line.end_voltage), 'max_thrust': _num(line.max_thrust)}


def limit_voltage(cal: Calibration, fit: RunFit, direction: str) -> float | None:
    """Where the run's current reaches the limit (also beyond +-10 V); None if unknown."""
    limit = cal.model.current_limit
    if limit is None:
        return None
    return fit.amplifier.limit_voltage(limit.value, 1 if direction == 'forward' else -1)


def reaches_limit(cal: Calibration, fit: RunFit, direction: str) -> bool:
    v = limit_voltage(cal, fit, direction)
    return v is not None and abs(v) <= VOLTAGE_LIMIT + LIMIT_REACH_TOLERANCE


def report(cal: Calibration, model: ConfigModel | None = None) -> dict:
    """Everything the fit found, as plain JSON-ready data (no NaN: unknown is None)."""
    runs = []
    for fit in cal.runs:
        run = fit.run
        entry = {
            'label': run.title, 'run': run.name, 'file': run.source,
            'lines': list(run.line_range), 'points': len(run.voltage),
            'recorded_gain': run.gain, 'recorded_offset_bias': run.offset_bias,
            'gain': _est(Estimate(fit.gain, fit.amplifier.gain_se, fit.amplifier.line.dof)),
            'deadzone': _est(fit.deadzone), 'curve_shift': _est(fit.curve_shift),
            'amplifier_bias': _est(fit.amplifier_bias), 'offset_bias': _est(fit.offset_bias),
            'friction_current': _est(fit.friction_current),
        }
        for d in DIRECTIONS:
            df = fit.direction(d)
            sign = 1 if d == 'forward' else -1
            on_limit = fit.amplifier.on_limit & (np.sign(run.current) == sign)
            entry[d] = {
                **_thrust_line_dict(df.line),
                'measured_max_thrust': _num(df.measured_max_thrust),
                'speed_line_points': list(df.speed_points),
                'direct': _line_dict(df.direct),
                'direct_points': list(df.thrust_points),
                'thrust_coeff': _proportional_dict(df.curve),
                'current_limit_voltage': _num(limit_voltage(cal, fit, d)),
                'reaches_current_limit': reaches_limit(cal, fit, d),
                'points_on_current_limit': [int(x) for x in run.lines[on_limit]],
                'thrust_per_amp': _num(df.line.slope.value / fit.gain),
            }
        runs.append(entry)
    m = cal.model
    tuning = cal.tuning
    out = {
        'files': list(dict.fromkeys(f.run.source for f in cal.runs)),
        'runs': runs,
        'thrust_curve': {
            **{d: _proportional_dict(m.coeff[d]) for d in DIRECTIONS},
            'spread_between_runs': {d: _num(v) for d, v in m.curve_spread.items()},
            'one_curve': m.one_curve, 'tolerance': m.curve_tolerance,
        },
        'model': {
            'thrust_per_amp': {d: _est(m.thrust_per_amp[d]) for d in DIRECTIONS},
            'friction_current': _est(m.friction_current),
            'current_limit': _est(m.current_limit), 'points_on_current_limit': m.limit_points,
        },
        'tuning': {
            'gain': _num(tuning.gain),
            'offset_corrections': {k: _num(v) for k, v in tuning.offset_corrections.items()},
            'deadzone': _num(tuning.deadzone),
            'expected': ({d: _thrust_line_dict(line) for d, line in tuning.expected.items()}
                         if tuning.expected else None),
        },
        'config': None,
        'warnings': list(cal.warnings),
    }
    if model is not None:
        out['config'] = {'run': model.run, 'fields': dict(model.fields),
                         'ci95': {k: _num(v) for k, v in model.uncertainty.items()}}
    return out


COMPARISON_FRACTIONS = (0.05, 0.25, 0.5, 0.75, 1.0)  # of the smaller maximum thrust


def compare_with_config(model: ConfigModel, old: SystemConfig, new: SystemConfig,
                        name: str) -> dict:
    """The fitted fields against a config's, and the voltages both give for the same
    thrusts, with the fit's 95 % voltage error; ``new`` is ``old`` with the fit merged."""
    j = old.names.index(name)
    before, after = old.thrusters[j], new.thrusters[j]
    fields = []
    for key in MODEL_FIELDS:
        a, b = getattr(before, key), getattr(after, key)
        fields.append({'field': key, 'config': a, 'fit': b,
                       'change_percent': _num(100.0 * (b - a) / a) if a else None})
    models_old, models_new = ThrusterModels.from_config(old), ThrusterModels.from_config(new)
    rows = []
    for d, sign in (('reverse', -1), ('forward', 1)):
        top = min(getattr(before, f'max_{d}_thrust'), getattr(after, f'max_{d}_thrust'))
        fractions = COMPARISON_FRACTIONS if sign > 0 else COMPARISON_FRACTIONS[::-1]
        line = model.lines[d]
        for fraction in fractions:
            thrust = sign * fraction * top
            command = np.zeros(len(old.names))
            command[j] = thrust
            v_old = float(models_old.thrust_to_voltage(command)[j])
            v_new = float(models_new.thrust_to_voltage(command)[j])
            rows.append({'thrust': thrust, 'config_voltage': v_old, 'fit_voltage': v_new,
                         'difference': v_new - v_old,
                         'fit_ci95': _num(t975(line.slope.dof) * line.voltage_se(thrust))})
    return {'thruster': name, 'fields': fields, 'voltages': rows}
