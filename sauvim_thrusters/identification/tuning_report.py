"""The tuning report of a calibration: the config fields of an amplifier setting (the
``thrusters.<name>.*`` snippet), the JSON-ready report of everything the fit found, and the
comparison with a config. Pure numpy; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .calibration import (DIRECTIONS, LIMIT_REACH_TOLERANCE, Calibration, RunFit,
                          ThrustLine, curve_verdict, thrust_errors)
from ..vehicle.config import SystemConfig
from ..vehicle.param_schema import THRUSTER_PARAMS, VOLTAGE_LIMIT
from .line_fits import Estimate, LineFit, ProportionalFit, ci95, t975
from ..models.thruster_model import ThrusterModels

# The thruster fields the fit identifies, in config/sauvim.yaml order.
MODEL_FIELDS = tuple(s.name for s in THRUSTER_PARAMS if s.name in (
    'max_forward_thrust', 'max_reverse_thrust', 'forward_slope', 'reverse_slope',
    'forward_deadzone', 'reverse_deadzone', 'voltage_offset', 'forward_thrust_coeff',
    'reverse_thrust_coeff'))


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
                               ci95(f.max_thrust_se, f.slope.dof)),
        'max_reverse_thrust': (math.floor(10.0 * max_r + 1e-9) / 10.0,
                               ci95(r.max_thrust_se, r.slope.dof)),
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
    return {'k': _num(fit.k), 'se': _num(fit.se), 'ci95': _num(ci95(fit.se, fit.n - 1)),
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
        goodness = thrust_errors(cal.model, fit)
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
                'thrust_error': goodness[d].to_dict() if goodness[d] is not None else None,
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
            'verdict': curve_verdict(m),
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
