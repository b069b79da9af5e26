"""Thruster identification and amplifier tuning from test-rig sweeps (paper Fig. 4-6).

The runs come from rig_data (one voltage sweep per amplifier setting), the line fits
from line_fits; the config snippet and the report of a calibration are in tuning_report.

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

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..models import VOLTAGE_LIMIT
from .line_fits import (AmplifierFit, ErrorFigures, Estimate, LineFit, ProportionalFit,
                        errors, fit_amplifier, fit_line, fit_proportional)
from .rig_data import RigDataError, RunData, label_runs

DIRECTIONS = ('forward', 'reverse')
MIN_POINTS = 2        # a line needs two points
RELIABLE_POINTS = 5   # below this a fit is reported with a warning and its confidence
CURVE_TOLERANCE = 0.05  # Fig. 6: runs agree on k within this fraction (or 3 sigma)
LIMIT_REACH_TOLERANCE = 0.05  # V: a run whose limit voltage is this close to 10 V reaches it
# The lines may miss the thrust readings by this fraction of the max thrust before the fit
# says they are the wrong model (when a curve fits the same readings far better).
LINEARITY_TOLERANCE = 0.05


# --------------------------------------------------------------------------- fit results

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
    for fit in fits:
        _check_linear(fit, model, warnings)
    return Calibration(fits, model, warnings)


def thrust_errors(model: ThrusterModel, fit: RunFit) -> dict[str, ErrorFigures | None]:
    """Goodness of fit in the user's units: the model's lines at this run's setting against
    its thrust readings, per direction (None without readings), in N and % of the run's
    largest thrust reading."""
    run = fit.run
    has = ~np.isnan(run.thrust)
    if not has.any():
        return {d: None for d in DIRECTIONS}
    top = float(np.max(np.abs(run.thrust[has])))
    out = {}
    for d, line in model.lines_for(fit).items():
        use = has & (np.sign(run.thrust) == line.sign)
        if not use.any():
            out[d] = None
            continue
        out[d] = errors(line_thrust(line, run.voltage[use]), run.thrust[use], top)
    return out


def line_thrust(line: ThrustLine, voltage: np.ndarray) -> np.ndarray:
    """Thrust of a direction's line at some voltages: 0 inside the dead zone, the maximum
    thrust past the line's end (the current limit)."""
    span = np.clip(line.sign * (np.asarray(voltage, float) - line.zero_voltage.value), 0.0,
                   line.sign * (line.end_voltage - line.zero_voltage.value))
    return line.sign * line.slope.value * span


def _check_linear(fit: RunFit, model: ThrusterModel, warnings: list[str]) -> None:
    """Name the better model when the readings are a curve, not the paper's lines."""
    run = fit.run
    for d, e in thrust_errors(model, fit).items():
        if e is None or e.max_percent <= 100 * LINEARITY_TOLERANCE:
            continue
        sign = 1 if d == 'forward' else -1
        use = _thrust_readings(run, sign) & ~fit.amplifier.on_limit
        if use.sum() < 6:
            continue
        v, t = run.voltage[use], run.thrust[use]
        line_rms = float(np.std(t - np.polyval(np.polyfit(v, t, 1), v)))
        curve_rms = float(np.std(t - np.polyval(np.polyfit(v, t, 2), v)))
        if curve_rms < 0.5 * line_rms:
            warnings.append(
                f"{_where(run)}: the {d} thrust is a curve, not the paper's line: the lines "
                f'miss it by up to {e.max_n:.2f} N ({e.max_percent:.1f} % of max thrust, rms '
                f'{e.rms_percent:.1f} %) where a quadratic leaves {curve_rms:.2f} N rms. An '
                'open-loop ESC thruster (T200 class)? Fit the ESC model instead: Blue Robotics '
                'bench tables, or a rig CSV with a supply_voltage_V column and --model esc')


def curve_verdict(model: ThrusterModel) -> str:
    """The Fig. 6 check in words that match its numbers."""
    spread = {d: s for d, s in model.curve_spread.items() if s is not None}
    if not spread:
        return 'one run only: nothing to compare'
    figures = ', '.join(f'{d} {100 * s:.1f} %' for d, s in spread.items())
    tolerance = f'{100 * model.curve_tolerance:g} %'
    if not model.one_curve:
        return f'NO (runs differ by up to {figures}; beyond {tolerance} and 3 sigma)'
    beyond = [d for d, s in spread.items() if s > model.curve_tolerance]
    if beyond:
        return (f'yes within the noise (runs differ by up to {figures}: {", ".join(beyond)} '
                f'beyond the {tolerance} tolerance but within 3 sigma of each run\'s k)')
    return f'yes (runs differ by at most {figures}; tolerance {tolerance})'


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
