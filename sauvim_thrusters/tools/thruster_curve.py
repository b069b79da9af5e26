"""thruster_curve: evaluate a configured thruster model, to check a fit before going in the water.

    thruster_curve PARAMS_FILE... --thruster NAME [--supply-voltage V]
                   (--input-voltage V... | --pwm US... | --thrust N...) [--json]

Thrust for inputs (normalised +-10 V, or the ESC's PWM pulses from the thruster's
``pwm.*`` parameters), or the input for thrusts, with the model the allocator and the
estimator use (thruster_model). Several params files are merged in order, as the nodes merge
``--params-file`` arguments (the vehicle's config, then the snippet ``fit_thruster --yaml``
wrote); the snippet alone works too (a thruster's curve does not depend on where it sits).
An ESC thruster is evaluated at ``--supply-voltage``, by default at its configured
``supply_voltage``; a current-amplifier thruster (model: lines) does not depend on the
supply. ``--json`` prints ``{"supply_V": ..., "input_V": [...], "pwm_us": [...],
"thrust_N": [...]}`` (``supply_V`` and ``pwm_us`` are null for a current-amplifier thruster,
which has no PWM). Warnings (a thrust beyond full throttle, a supply outside what the model
covers) go to stderr. No ROS needed.

Exit codes: 0 done, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.param_schema import thruster_param
from ..vehicle.params_file import read_params_file
from ..models.esc_model import INPUT_LIMIT, PwmMap
from ..models.thruster_model import ThrusterModels

PROG = 'thruster_curve'


class UsageError(Exception):
    """Bad input: exit code 2."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description='Evaluate a configured thruster model: thrust for inputs '
                               '(normalised volts or PWM pulses) or the input for thrusts, at '
                               'a supply voltage.',
        epilog='Inputs are the +-10 V cmd_voltage the allocator publishes (+-10 V = full '
               'forward / reverse throttle of an ESC); PWM uses the thruster\'s pwm.neutral, '
               'pwm.forward and pwm.reverse. Exit code 2 on bad input.')
    p.add_argument('params_files', nargs='+', metavar='PARAMS_FILE',
                   help='ROS 2 params file(s) (YAML), merged in order: e.g. the vehicle\'s '
                        'config and the snippet fit_thruster --yaml wrote, or the snippet '
                        'alone')
    p.add_argument('--thruster', required=True, metavar='NAME', help='thruster name')
    p.add_argument('--supply-voltage', type=float, metavar='V',
                   help='supply (battery) voltage to evaluate an ESC thruster at (default: '
                        'its supply_voltage); a current-amplifier thruster does not depend '
                        'on it')
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument('--input-voltage', type=float, nargs='+', metavar='V',
                      help='inputs in V (-10..10): print their thrusts')
    what.add_argument('--pwm', type=float, nargs='+', metavar='US',
                      help='ESC pulse widths in us: print their thrusts')
    what.add_argument('--thrust', type=float, nargs='+', metavar='N',
                      help='thrusts in N: print the inputs that give them')
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        doc, warnings = evaluate(args)
    except UsageError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    for warning in warnings:
        print(f'{PROG}: warning: {warning}', file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(_table(doc, args.thruster))
    return 0


def _config(paths: list[str], thruster: str) -> SystemConfig:
    """The config of the merged params files; a snippet of thruster fields alone (no
    ``thruster_names``, as fit_thruster --yaml writes) is read as a vehicle of its own."""
    params: dict = {}
    for path in paths:
        try:
            params.update(read_params_file(path, 'allocator_node'))
        except ConfigError as err:
            raise UsageError(f'{path}: {err}') from None
        except OSError as err:
            raise UsageError(f'{path}: cannot read: {err.strerror or err}') from None
    if 'thruster_names' not in params:
        params = _snippet_vehicle(params, thruster)
    try:
        return SystemConfig.from_parameters(params)
    except ConfigError as err:
        raise UsageError(f'{", ".join(paths)}: {err}') from None


def _snippet_vehicle(params: dict, thruster: str) -> dict:
    """The thrusters a snippet describes, each at the origin pushing forward where the snippet
    has no geometry, and only surge controlled: their curves need no vehicle."""
    names = sorted({key.split('.')[1] for key in params if key.startswith('thrusters.')
                    and key.count('.') >= 2}) or [thruster]
    vehicle = {'thruster_names': names, 'controlled_axes': ['surge']}
    for name in names:
        vehicle[thruster_param(name, 'position')] = [0.0, 0.0, 0.0]
        vehicle[thruster_param(name, 'direction')] = [1.0, 0.0, 0.0]
    return {**vehicle, **params}


def _finite(values, option: str) -> list[float]:
    for v in values:
        if not math.isfinite(v):
            raise UsageError(f'{option}: {v} is not a finite number')
    return list(values)


def evaluate(args) -> tuple[dict, list[str]]:
    """The JSON document and the warnings for parsed arguments."""
    cfg = _config(args.params_files, args.thruster)
    if args.thruster not in cfg.names:
        raise UsageError(f"{', '.join(args.params_files)} has no thruster '{args.thruster}' "
                         f"(thrusters: {', '.join(cfg.names)})")
    supply = args.supply_voltage
    if supply is not None and not (math.isfinite(supply) and supply > 0.0):
        raise UsageError(f'--supply-voltage must be a voltage > 0, got {supply:g}')
    i = cfg.names.index(args.thruster)
    thruster = cfg.thrusters[i]
    esc = thruster.esc
    warnings = []
    models = ThrusterModels.from_config(cfg)
    if esc is not None:
        supply = esc.supply_voltage if supply is None else supply
        lo, hi = esc.curve.supply_range
        bounded, clamped = esc.curve.bounded_supply(supply)
        models.set_supply_voltage(np.where(np.arange(len(cfg.names)) == i, supply,
                                           models.supply_voltage))
        if clamped:
            warnings.append(f'{supply:g} V is outside what the model covers ({lo:g}-{hi:g} V '
                            f'measured, extrapolated to {bounded:g} V): evaluated at '
                            f'{bounded:g} V')
    elif supply is not None:
        warnings.append(f"'{args.thruster}' is a current-amplifier thruster (model: lines): "
                        f'its thrust does not depend on the supply voltage ({supply:g} V '
                        'not used)')
        supply = None
    pwm: PwmMap | None = esc.pwm if esc is not None else None
    if args.pwm is not None:
        if pwm is None:
            raise UsageError(f"--pwm: '{args.thruster}' is a current-amplifier thruster "
                             '(model: lines); it takes input voltages, not PWM')
        pulses = np.array(_finite(args.pwm, '--pwm'))
        ends = sorted((pwm.reverse, pwm.forward))
        outside = pulses[(pulses < ends[0]) | (pulses > ends[1])]
        if outside.size:
            raise UsageError(f'--pwm: {outside[0]:g} us is outside the ESC\'s pulse range '
                             f'{ends[0]:g}..{ends[1]:g} us (pwm.reverse, pwm.forward)')
        inputs = pwm.to_input(pulses)
        thrusts = _thrusts(models, i, inputs)
    elif args.input_voltage is not None:
        inputs = np.array(_finite(args.input_voltage, '--input-voltage'))
        if np.any(np.abs(inputs) > INPUT_LIMIT):
            bad = inputs[np.abs(inputs) > INPUT_LIMIT][0]
            raise UsageError(f'--input-voltage: {bad:g} V is outside the input range '
                             f'+-{INPUT_LIMIT:g} V')
        thrusts = _thrusts(models, i, inputs)
    else:
        asked = np.array(_finite(args.thrust, '--thrust'))
        inputs = np.array([_input(models, i, t) for t in asked])
        thrusts = _thrusts(models, i, inputs)
        for t, got in zip(asked, thrusts):
            if abs(got - t) > 1e-6 * max(1.0, abs(t)):
                warnings.append(f'{t:g} N is beyond what the thruster gives at full throttle '
                                f'here: the input saturates at {got:.2f} N')
    return {'supply_V': supply, 'input_V': [float(v) for v in inputs],
            'pwm_us': ([float(p) for p in pwm.to_pwm(inputs)] if pwm is not None
                       else [None] * len(inputs)),
            'thrust_N': [float(t) for t in thrusts]}, warnings


def _thrusts(models: ThrusterModels, i: int, inputs: np.ndarray) -> np.ndarray:
    out = []
    for v in inputs:
        command = np.zeros(len(models.forward_slope))
        command[i] = v
        out.append(float(models.voltage_to_thrust(command)[i]))
    return np.array(out)


def _input(models: ThrusterModels, i: int, thrust: float) -> float:
    command = np.zeros(len(models.forward_slope))
    command[i] = thrust
    return float(models.thrust_to_voltage(command)[i])


def _table(doc: dict, name: str) -> str:
    supply = doc['supply_V']
    out = [f'{name} at {supply:g} V' if supply is not None else
           f'{name} (model: lines, independent of the supply voltage)',
           f'{"input V":>9s} {"PWM us":>8s} {"thrust N":>9s}']
    for v, p, t in zip(doc['input_V'], doc['pwm_us'], doc['thrust_N']):
        pulse = f'{p:8.1f}' if p is not None else f'{"-":>8s}'
        out.append(f'{v:9.3f} {pulse} {t:9.3f}')
    return '\n'.join(out)


if __name__ == '__main__':
    sys.exit(main())
