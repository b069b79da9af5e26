#!/usr/bin/env python3
"""Identify the driver's ESC plant (sim.kind: esc) from Blue Robotics bench tables.

    python scripts/identify_esc_plant.py ../shared/thruster-data/T200_*V.csv [--knots 10]

Steps (docs/esc_plant.md):
 1. thrust curve T = c2 w^2 + c3 |w|^3 per direction, least squares on all supplies;
 2. motor and propeller (k_e, R, load torque q2, q3 per direction, ESC idle current) from
    the supply current: at each measured point the duty the motor needs for its speed is
    d = (k_e |w| + R Q(w) / k_e) / V_s, and it draws i_s = d Q(w) / k_e + i_0;
 3. dead bands: midway between the last stopped and the first turning input;
 4. duty tables: per supply and direction, the duty at equally spaced throttle knots
    (non-decreasing, 0..1), least squares on the needed duties weighted by how much thrust
    a duty error costs there.
Then every table is swept through the plant's steady state (esc_plant.EscPlants) and
the thrust and current errors are printed; leave-one-supply-out refits on three supplies
and predicts each held-out one that lies inside the others. Prints the sim.* YAML block.
Needs scipy (in requirements.txt).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, lsq_linear

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table  # noqa: E402
from sauvim_thrusters.vehicle.param_schema import VOLTAGE_LIMIT  # noqa: E402
from sauvim_thrusters.vehicle.thruster_config import EscPlantConfig  # noqa: E402
from sauvim_thrusters.plant.esc_plant import EscPlants  # noqa: E402

PWM_NEUTRAL, PWM_SPAN = 1500.0, 400.0  # us: +-400 us = +-10 V
# The rotor inertia is not identifiable from steady tables: it is set so that the speed time
# constant about full forward throttle at the reference supply is --time-constant (the
# thrusters' time_constant, which the fault detector's response model uses).
REFERENCE_SUPPLY = 16.0  # V


def inputs(table) -> np.ndarray:
    return (table.pwm_us - PWM_NEUTRAL) / PWM_SPAN * VOLTAGE_LIMIT


def fit_thrust_curve(tables) -> tuple[tuple[float, float], tuple[float, float]]:
    w = np.concatenate([t.speed_rad_s for t in tables])
    thrust = np.concatenate([t.thrust_n for t in tables])
    out = []
    for sign in (1.0, -1.0):
        use = w * sign > 0.0
        a = np.abs(w[use])
        coeffs = lsq_linear(np.c_[a ** 2, a ** 3], np.abs(thrust[use]), bounds=(0.0, np.inf)).x
        out.append((float(coeffs[0]), float(coeffs[1])))
    return out[0], out[1]


def _torque(x, w):
    a = np.abs(w)
    return np.where(w >= 0.0, x[2] * a ** 2 + x[3] * a ** 3, x[4] * a ** 2 + x[5] * a ** 3)


def _needed_duty(x, w, supply):
    return (x[0] * np.abs(w) + x[1] * _torque(x, w) / x[0]) / supply


def fit_motor(tables) -> np.ndarray:
    """[k_e, R, q2_fwd, q3_fwd, q2_rev, q3_rev, i_0] from the supply current."""
    def residual(x):
        out = []
        for t in tables:
            turning = t.rpm != 0.0
            w = t.speed_rad_s[turning]
            d = _needed_duty(x, w, t.supply_voltage)
            current = d * _torque(x, w) / x[0] + x[6]
            out += [(current - t.current_a[turning]) / t.current_a.max(),
                    10.0 * np.maximum(d - 1.0, 0.0)]  # no duty above 100 %
        return np.concatenate(out)
    x0 = [0.014, 0.16, 3e-6, 2e-9, 2e-6, 4e-9, 0.4]
    bounds = ([1e-4, 1e-4, 0, 0, 0, 0, 0], [1.0, 10.0, 1e-3, 1e-6, 1e-3, 1e-6, 5.0])
    return least_squares(residual, x0, bounds=bounds, x_scale='jac').x


def dead_band(tables, sign: float) -> float:
    """Mean over supplies of the input midway between the last stopped and first turning."""
    edges = []
    for t in tables:
        u = inputs(t) * sign
        turning = (t.rpm != 0.0) & (u > 0.0)
        stopped = (t.rpm == 0.0) & (u >= 0.0) & (u < u[turning].min())
        edges.append(0.5 * (u[turning].min() + (u[stopped].max() if stopped.any() else 0.0)))
    return float(np.mean(edges))


def fit_duty_rows(tables, x, band: float, sign: float, knots: int,
                  thrust_curve) -> list[np.ndarray]:
    """Per table, the duty at ``knots`` throttle points (non-decreasing, 0..1)."""
    c2, c3 = thrust_curve
    grid = np.linspace(0.0, 1.0, knots)
    rows = []
    for t in tables:
        u = inputs(t) * sign
        use = (t.rpm != 0.0) & (u > band)
        w = t.speed_rad_s[use]
        a = np.abs(w)
        d = _needed_duty(x, w, t.supply_voltage)
        throttle = (u[use] - band) / (VOLTAGE_LIMIT - band)
        basis = np.array([np.interp(throttle, grid, np.eye(knots)[k]) for k in range(knots)]).T
        # thrust per unit duty there: dT/dw / (d(k_e w + R Q / k_e)/dw / V_s)
        dq = np.where(w >= 0.0, 2 * x[2] * a + 3 * x[3] * a * a, 2 * x[4] * a + 3 * x[5] * a * a)
        weight = (2 * c2 * a + 3 * c3 * a * a) * t.supply_voltage / (x[0] + x[1] * dq / x[0])
        cumulative = np.tril(np.ones((knots, knots)))  # knot values = cumsum(increments >= 0)
        inc = lsq_linear((basis * weight[:, None]) @ cumulative, d * weight,
                         bounds=(0.0, np.inf)).x
        rows.append(np.minimum(np.cumsum(inc), 1.0))
    return rows


def inertia_for(plant: EscPlantConfig, time_constant: float) -> float:
    """J giving this speed time constant about full forward throttle at REFERENCE_SUPPLY:
    tau = J / (k_e^2 / R + dQ/dw)."""
    plants = EscPlants((plant,))
    w, _, _ = plants.steady_state(np.array([VOLTAGE_LIMIT]), REFERENCE_SUPPLY)
    _, slope = plants.load_torque(w)
    damping = plant.back_emf_constant ** 2 / plant.winding_resistance + slope[0]
    return float(time_constant * damping)


def identify(tables, knots: int = 11, time_constant: float = 0.02268) -> EscPlantConfig:
    tables = sorted(tables, key=lambda t: t.supply_voltage)
    fwd_curve, rev_curve = fit_thrust_curve(tables)
    x = fit_motor(tables)
    bands = {s: dead_band(tables, s) for s in (1.0, -1.0)}
    duty = {s: fit_duty_rows(tables, x, bands[s], s, knots, fwd_curve if s > 0 else rev_curve)
            for s in (1.0, -1.0)}
    plant = EscPlantConfig(
        back_emf_constant=float(x[0]), winding_resistance=float(x[1]),
        idle_current=float(x[6]), forward_deadband=bands[1.0], reverse_deadband=bands[-1.0],
        duty_supplies=tuple(float(t.supply_voltage) for t in tables),
        forward_duty=tuple(float(v) for row in duty[1.0] for v in row),
        reverse_duty=tuple(float(v) for row in duty[-1.0] for v in row),
        forward_load_torque=(float(x[2]), float(x[3])),
        reverse_load_torque=(float(x[4]), float(x[5])),
        forward_thrust_curve=fwd_curve, reverse_thrust_curve=rev_curve, rotor_inertia=1.0)
    return replace(plant, rotor_inertia=inertia_for(plant, time_constant))


def sweep_errors(plant: EscPlantConfig, table) -> dict[str, dict[str, float]]:
    """Steady-state thrust and current errors of the plant on one table, per direction:
    thrust in % of the table's largest |thrust| and in N, current in A."""
    _, thrust, current = EscPlants((plant,) * len(table.pwm_us)).steady_state(
        inputs(table), table.supply_voltage)
    scale = np.abs(table.thrust_n).max()
    out = {}
    u = inputs(table)
    for name, side in (('forward', u > 0.0), ('reverse', u < 0.0)):
        e = thrust[side] - table.thrust_n[side]
        ei = np.abs(current[side]) - table.current_a[side]
        out[name] = {'max_pct': float(np.abs(e).max() / scale * 100),
                     'rms_pct': float(np.sqrt(np.mean(e ** 2)) / scale * 100),
                     'max_N': float(np.abs(e).max()),
                     'current_max_A': float(np.abs(ei).max()),
                     'current_rms_A': float(np.sqrt(np.mean(ei ** 2)))}
    return out


def print_errors(label: str, plant: EscPlantConfig, tables) -> float:
    worst = 0.0
    for t in tables:
        for name, e in sweep_errors(plant, t).items():
            worst = max(worst, e['max_pct'] / 5.0, e['rms_pct'] / 2.0)
            print(f'{label:>10} {t.supply_voltage:5.1f} V {name:8}: thrust error max '
                  f'{e["max_pct"]:4.2f} % ({e["max_N"]:.2f} N), rms {e["rms_pct"]:4.2f} % of '
                  f'max thrust; current error max {e["current_max_A"]:.2f} A, '
                  f'rms {e["current_rms_A"]:.2f} A')
    return worst


def yaml_block(plant: EscPlantConfig) -> str:
    def number(x: float) -> str:  # always a double for ROS (10.0, not the integer 10)
        text = f'{x:.6g}'
        return text if any(c in text for c in '.en') else text + '.0'

    def fmt(v):
        if isinstance(v, tuple):
            return '[' + ', '.join(number(x) for x in v) + ']'
        return number(v) if isinstance(v, float) else str(v)
    lines = ['sim:', '  kind: esc']
    for name in ('back_emf_constant', 'winding_resistance', 'idle_current', 'forward_deadband',
                 'reverse_deadband', 'duty_supplies', 'forward_duty', 'reverse_duty',
                 'forward_load_torque', 'reverse_load_torque', 'forward_thrust_curve',
                 'reverse_thrust_curve', 'rotor_inertia', 'pole_pairs', 'telemetry_rate',
                 'erpm_resolution'):
        lines.append(f'  {name}: {fmt(getattr(plant, name))}')
    return '\n'.join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('tables', nargs='+', help='Blue Robotics bench tables, one per supply')
    p.add_argument('--knots', type=int, default=11, help='duty knots per row (%(default)s)')
    p.add_argument('--time-constant', type=float, default=0.02268,
                   help='speed time constant about full forward throttle at '
                        f'{REFERENCE_SUPPLY:g} V, s, which sets the rotor inertia '
                        "(%(default)s, the configs' time_constant)")
    args = p.parse_args(argv)
    tables = sorted((read_bluerobotics_table(f) for f in args.tables),
                    key=lambda t: t.supply_voltage)
    plant = identify(tables, args.knots, args.time_constant)
    print('Fit on every table (steady-state sweep of the identified plant):')
    worst = print_errors('all', plant, tables)
    print('Leave one supply out (fit on the others, predict the held-out one inside them):')
    for k in range(1, len(tables) - 1):
        held = tables[k]
        others = tables[:k] + tables[k + 1:]
        print_errors(f'LOSO {held.supply_voltage:g}V',
                     identify(others, args.knots, args.time_constant), [held])
    print(f'Worst error relative to the 5 % max / 2 % rms targets: {worst:.2f} '
          f'({"met" if worst <= 1.0 else "NOT met"})')
    print(yaml_block(plant))
    return 0 if worst <= 1.0 else 1


if __name__ == '__main__':
    sys.exit(main())
