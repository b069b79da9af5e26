"""Per-thruster config: a thruster's model (lines or ESC) and its simulated plant.

The dataclasses (ThrusterConfig, EscConfig, PlantConfig, EscPlantConfig) and their readers
from flat ``thrusters.<name>.*`` parameters, with the checks that need several fields at
once (voltage reach of the lines, an ESC curve's supply range, duty tables); config.py
builds the whole vehicle from them.

No rclpy import: pure Python + numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from ..models.esc_model import EscCurve, PwmMap, curve_problem
from .param_schema import (ESC_DERIVED_FIELDS, ESC_PARAMS, ESC_PLANT_PARAMS, PLANT_KIND,
                           PLANT_PARAMS, PLANT_PREFIX, THRUSTER_PARAMS, VOLTAGE_LIMIT,
                           thruster_param)
from .param_spec import ConfigError, read_param


@dataclass(frozen=True)
class PlantConfig:
    """True parameters of the simulated amplifier, rotor and Hall sensor."""

    amplifier_gain: float
    offset_bias: float
    current_limit: float
    friction_current: float
    torque_constant: float
    forward_torque_coeff: float
    reverse_torque_coeff: float
    forward_thrust_coeff: float
    reverse_thrust_coeff: float
    rotor_inertia: float
    hall_pulses_per_rev: int
    gear_ratio: float
    kind: str = 'amplifier'


@dataclass(frozen=True)
class EscPlantConfig:
    """True parameters of a simulated ESC, brushless motor, propeller and eRPM telemetry."""

    back_emf_constant: float
    winding_resistance: float
    idle_current: float
    forward_deadband: float
    reverse_deadband: float
    duty_supplies: tuple[float, ...]
    forward_duty: tuple[float, ...]
    reverse_duty: tuple[float, ...]
    forward_load_torque: tuple[float, float]
    reverse_load_torque: tuple[float, float]
    forward_thrust_curve: tuple[float, float]
    reverse_thrust_curve: tuple[float, float]
    rotor_inertia: float
    pole_pairs: int = 7
    telemetry_rate: float = 100.0
    erpm_resolution: float = 100.0
    kind: str = 'esc'


@dataclass(frozen=True)
class EscConfig:
    """An ESC thruster's identified curve, its nominal supply and its PWM pulses."""

    supply_voltage: float
    pwm: PwmMap
    curve: EscCurve
    # The line fields left out and derived from the curve (derived again when the supply
    # changes; to_parameters leaves them out too).
    derived: tuple[str, ...] = ()


@dataclass(frozen=True)
class ThrusterConfig:
    name: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    max_forward_thrust: float
    max_reverse_thrust: float
    forward_slope: float
    reverse_slope: float
    forward_deadzone: float
    reverse_deadzone: float
    voltage_offset: float
    forward_thrust_coeff: float
    reverse_thrust_coeff: float
    min_thrust: float
    weight: float
    capacity: float
    time_constant: float
    plant: PlantConfig | None = None
    model: str = 'lines'
    esc: EscConfig | None = None
    joint: str = ''  # its joint in the robot description ('' = the joint named as it)
    thrust_sign: int = 1  # -1: positive thrust against the joint axis


def read_thruster(params: Mapping[str, Any], name: str) -> ThrusterConfig:
    """Thruster ``name``'s validated config from flat parameters; ConfigError names the field."""
    specs = {spec.name: spec for spec in THRUSTER_PARAMS}
    model = read_param(params, thruster_param(name, 'model'), specs['model'])
    esc = _read_esc(params, name) if model == 'esc' else None
    derived = esc_line_fields(esc) if esc is not None else {}
    values = {spec.name: read_param(params, thruster_param(name, spec.name), spec,
                                    derived.get(spec.name)) for spec in THRUSTER_PARAMS}
    del values['model']
    if values['thrust_sign'] == 0:
        raise ConfigError(thruster_param(name, 'thrust_sign'), 'must be +1 or -1, got 0')
    if esc is not None:
        esc = replace(esc, derived=tuple(
            f for f in ESC_DERIVED_FIELDS if params.get(thruster_param(name, f)) is None))
        _check_esc_thrusts(name, values, derived)
        _check_min_thrust(name, values)
        return ThrusterConfig(name=name, plant=_read_plant(params, name), model=model, esc=esc,
                              **_unit_direction(name, values))
    values = _unit_direction(name, values)
    v_fwd = (values['forward_deadzone'] + values['max_forward_thrust'] / values['forward_slope']
             + values['voltage_offset'])
    if v_fwd > VOLTAGE_LIMIT + 1e-9:
        raise ConfigError(thruster_param(name, 'max_forward_thrust'),
                          f'needs {v_fwd:.4g} V with this slope, dead zone and offset; the '
                          f'amplifier input stops at {VOLTAGE_LIMIT:g} V')
    v_rev = (-values['reverse_deadzone'] - values['max_reverse_thrust'] / values['reverse_slope']
             + values['voltage_offset'])
    if v_rev < -VOLTAGE_LIMIT - 1e-9:
        raise ConfigError(thruster_param(name, 'max_reverse_thrust'),
                          f'needs {v_rev:.4g} V with this slope, dead zone and offset; the '
                          f'amplifier input stops at {-VOLTAGE_LIMIT:g} V')
    _check_min_thrust(name, values)
    return ThrusterConfig(name=name, plant=_read_plant(params, name), **values)


def _check_min_thrust(name: str, values: dict) -> None:
    if values['min_thrust'] >= min(values['max_forward_thrust'], values['max_reverse_thrust']):
        raise ConfigError(thruster_param(name, 'min_thrust'),
                          'must be below both max_forward_thrust and max_reverse_thrust')


def _unit_direction(name: str, values: dict) -> dict:
    dir_param = thruster_param(name, 'direction')
    norm = math.sqrt(sum(c * c for c in values['direction']))
    if norm == 0.0:
        raise ConfigError(dir_param, 'is the zero vector; it must be a unit vector')
    if abs(norm - 1.0) > 1e-3:
        raise ConfigError(dir_param, f'is not a unit vector (norm {norm:.6g})')
    values['direction'] = tuple(c / norm for c in values['direction'])
    values['position'] = tuple(values['position'])
    return values


def _read_esc(params: Mapping[str, Any], name: str) -> EscConfig:
    v = {spec.name: read_param(params, thruster_param(name, spec.name), spec)
         for spec in ESC_PARAMS}
    try:
        pwm = PwmMap(v['pwm.neutral'], v['pwm.forward'], v['pwm.reverse'])
    except ValueError as err:
        raise ConfigError(thruster_param(name, 'pwm.forward'), str(err)) from None
    supplies, knots = np.array(v['esc.supply_voltages']), np.array(v['esc.input_knots'])
    table = np.array(v['esc.speed_table'], dtype=float)
    if table.size != supplies.size * knots.size:
        raise ConfigError(thruster_param(name, 'esc.speed_table'),
                          f'must hold {supplies.size} x {knots.size} = '
                          f'{supplies.size * knots.size} speeds (one row of esc.input_knots per '
                          f'esc.supply_voltages entry), got {table.size}')
    forward, reverse = tuple(v['esc.forward_thrust_curve']), tuple(v['esc.reverse_thrust_curve'])
    problem = curve_problem(supplies, knots, table.reshape(supplies.size, knots.size),
                            forward, reverse)
    if problem:
        raise ConfigError(thruster_param(name, 'esc.' + problem[0]), problem[1])
    curve = EscCurve(supplies, knots, table.reshape(supplies.size, knots.size), forward,
                     reverse)
    supply = v['supply_voltage']
    bounded, clamped = curve.bounded_supply(supply)
    if clamped:
        lo, hi = curve.supply_range
        raise ConfigError(thruster_param(name, 'supply_voltage'),
                          f'{supply:g} V is outside what the ESC model covers: measured '
                          f'{lo:g}-{hi:g} V, extrapolated up to {abs(bounded - supply):g} V '
                          'less than asked; fit the thruster at this supply')
    return EscConfig(supply, pwm, curve)


def esc_parameters(name: str, esc: EscConfig) -> dict[str, Any]:
    """The ``thrusters.<name>.*`` ESC parameters of an ESC thruster (model, supply, pwm,
    curve), as from_parameters reads them."""
    c = esc.curve
    return {thruster_param(name, k): value for k, value in (
        ('model', 'esc'), ('supply_voltage', esc.supply_voltage),
        ('pwm.neutral', esc.pwm.neutral), ('pwm.forward', esc.pwm.forward),
        ('pwm.reverse', esc.pwm.reverse),
        ('esc.supply_voltages', c.supply_voltages.tolist()),
        ('esc.input_knots', c.input_knots.tolist()),
        ('esc.speed_table', c.speed_table.ravel().tolist()),
        ('esc.forward_thrust_curve', list(c.forward_thrust_curve)),
        ('esc.reverse_thrust_curve', list(c.reverse_thrust_curve)))}


def esc_line_fields(esc: EscConfig) -> dict[str, float]:
    """The line fields an ESC thruster derives from its curve at its nominal supply, for
    what still reads them (min_power weights, the fault detector's expected speed):
    the full-throttle thrusts (rounded down to 0.1 N), per direction the least-squares
    line T = slope (v -+ dead zone) over the knots with thrust and k of T = k w|w| over
    the knots' speeds."""
    curve = esc.curve
    speeds = curve.speeds_at(curve.bounded_supply(esc.supply_voltage)[0])
    thrust = curve.thrust_of_speed(speeds)
    v = curve.input_knots
    out: dict[str, float] = {}
    for d, sign in (('forward', 1.0), ('reverse', -1.0)):
        use = sign * thrust > 0.0
        x, y = sign * v[use], sign * thrust[use]
        out[f'max_{d}_thrust'] = math.floor(10.0 * float(y.max()) + 1e-9) / 10.0
        out[f'full_{d}_thrust'] = float(y.max())
        slope, intercept = np.polyfit(x, y, 1) if use.sum() >= 2 else (y.max() / 10.0, 0.0)
        out[f'{d}_slope'] = float(max(slope, 1e-6))
        out[f'{d}_deadzone'] = float(min(max(-intercept / slope, 0.0), VOLTAGE_LIMIT))
        w = speeds[use]
        out[f'{d}_thrust_coeff'] = float(np.sum(w ** 2 * y) / np.sum(w ** 4))
    return out


def _check_esc_thrusts(name: str, values: dict, derived: dict) -> None:
    for d in ('forward', 'reverse'):
        key = f'max_{d}_thrust'
        full = derived[f'full_{d}_thrust']
        if values[key] > full + 1e-9:
            raise ConfigError(thruster_param(name, key),
                              f'{values[key]:g} N is more than the ESC model gives at full '
                              f'{d} throttle at supply_voltage ({full:.4g} N)')


def _read_plant(params: Mapping[str, Any], name: str) -> PlantConfig | EscPlantConfig | None:
    if read_param(params, thruster_param(name, PLANT_PREFIX + 'kind'), PLANT_KIND) == 'esc':
        return _read_esc_plant(params, name)
    keys = {spec.name: thruster_param(name, PLANT_PREFIX + spec.name) for spec in PLANT_PARAMS}
    required = [spec for spec in PLANT_PARAMS if spec.default is None]
    if not any(params.get(keys[spec.name]) is not None for spec in required):
        return None
    values = {spec.name: read_param(params, keys[spec.name], spec) for spec in PLANT_PARAMS}
    return PlantConfig(**values)


def _read_esc_plant(params: Mapping[str, Any], name: str) -> EscPlantConfig:
    def key(field_name):
        return thruster_param(name, PLANT_PREFIX + field_name)
    values = {spec.name: read_param(params, key(spec.name), spec) for spec in ESC_PLANT_PARAMS}
    inertia = next(spec for spec in PLANT_PARAMS if spec.name == 'rotor_inertia')
    values['rotor_inertia'] = read_param(params, key('rotor_inertia'), inertia)
    supplies = values['duty_supplies']
    if not supplies or any(b <= a for a, b in zip(supplies, supplies[1:])):
        raise ConfigError(key('duty_supplies'), 'must be one or more increasing voltages')
    for d in ('forward_duty', 'reverse_duty'):
        table = values[d]
        if len(table) < 2 * len(supplies) or len(table) % len(supplies):
            raise ConfigError(key(d), f'needs the same number (at least 2) of duties for each '
                                      f'of the {len(supplies)} duty_supplies, got {len(table)}')
        knots = len(table) // len(supplies)
        for r in range(len(supplies)):
            row = table[r * knots:(r + 1) * knots]
            if any(b < a for a, b in zip(row, row[1:])):
                raise ConfigError(key(d), f'row {r} (at {supplies[r]:g} V) must not decrease '
                                          'with the throttle')
        values[d] = tuple(table)
    for field_name in ('duty_supplies', 'forward_load_torque', 'reverse_load_torque',
                       'forward_thrust_curve', 'reverse_thrust_curve'):
        values[field_name] = tuple(values[field_name])
    for d in ('forward', 'reverse'):
        if not any(values[f'{d}_load_torque']) or not any(values[f'{d}_thrust_curve']):
            raise ConfigError(key(f'{d}_load_torque'),
                              f'{d} load torque and thrust curves must not be all zero')
    return EscPlantConfig(**values)
