"""Per-call cost of the thruster models for 8 thrusters: the ESC model's thrust -> input
beside the paper model's (the target: at most 1.5x), and the paper model's plain Python loop
beside the same arithmetic as a numba kernel and as a numpy expression.

    python benchmarks/bench_thruster_models.py [--calls N] [--rounds R]

Every variant runs in the same process, rounds interleaved, on the same random thrusts;
the figure is the median over rounds of the mean per call. The ESC configuration is
config/sauvim.yaml with all 8 thrusters T200s on ESCs (the shared Blue Robotics tables)."""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sauvim_thrusters.identification import esc_report  # noqa: E402
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table  # noqa: E402
from sauvim_thrusters.vehicle.config import SystemConfig, load_config  # noqa: E402
from sauvim_thrusters.vehicle.param_schema import VOLTAGE_LIMIT, thruster_param  # noqa: E402
from sauvim_thrusters.vehicle.thruster_config import esc_parameters  # noqa: E402
from sauvim_thrusters.identification.esc_fit import fit_esc  # noqa: E402
from sauvim_thrusters.models.thruster_model import ZERO_THRUST, ThrusterModels  # noqa: E402

TABLES = ROOT.parent / 'shared' / 'thruster-data'


def esc_config(cfg: SystemConfig) -> SystemConfig:
    fit = fit_esc([read_bluerobotics_table(TABLES / f'T200_{s}V.csv') for s in (10, 12, 16, 20)],
                  held_out=False)
    params = cfg.to_parameters()
    for name in cfg.names:
        for field in ('max_forward_thrust', 'max_reverse_thrust', 'forward_slope',
                      'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
                      'forward_thrust_coeff', 'reverse_thrust_coeff'):
            del params[thruster_param(name, field)]
        params.update(esc_parameters(name, esc_report.esc_config(fit, 16.0)))
    return SystemConfig.from_parameters(params)


def numpy_lines(m: ThrusterModels):
    """The paper's map as numpy expressions (the pre-numba form)."""
    def thrust_to_voltage(t):
        x = np.where(t > ZERO_THRUST, m.forward_deadzone + t / m.forward_slope,
                     np.where(t < -ZERO_THRUST, -m.reverse_deadzone + t / m.reverse_slope, 0.0))
        return np.clip(x + m.voltage_offset, -VOLTAGE_LIMIT, VOLTAGE_LIMIT)
    return thrust_to_voltage


def numba_lines(m: ThrusterModels):
    """The paper model as a numba kernel, or None without numba."""
    try:
        from numba import njit
    except ImportError:
        return None

    @njit(cache=False, error_model='numpy')
    def kernel(thrust, forward_deadzone, forward_slope, reverse_deadzone, reverse_slope,
               offset):
        v = np.empty(thrust.size)
        for i in range(thrust.size):
            t = thrust[i]
            if t > ZERO_THRUST:
                x = forward_deadzone[i] + t / forward_slope[i]
            elif t < -ZERO_THRUST:
                x = -reverse_deadzone[i] + t / reverse_slope[i]
            else:
                x = 0.0
            v[i] = min(max(x + offset[i], -VOLTAGE_LIMIT), VOLTAGE_LIMIT)
        return v

    def thrust_to_voltage(t):
        thrust = np.asarray(t, dtype=float)
        if thrust.shape != m.forward_slope.shape:  # the check the old wrapper made
            raise ValueError('one value per thruster')
        return kernel(thrust, m.forward_deadzone, m.forward_slope, m.reverse_deadzone,
                      m.reverse_slope, m.voltage_offset)
    thrust_to_voltage(np.zeros(m.forward_slope.size))  # compile outside the timing
    return thrust_to_voltage


def per_call(fn, inputs) -> float:
    start = time.perf_counter()
    for x in inputs:
        fn(x)
    return (time.perf_counter() - start) / len(inputs)


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--calls', type=int, default=2000, help='calls per round')
    p.add_argument('--rounds', type=int, default=31, help='rounds (the median is printed)')
    args = p.parse_args()
    lines_cfg = load_config(str(ROOT / 'config' / 'sauvim.yaml'))
    lines = ThrusterModels.from_config(lines_cfg)
    esc = ThrusterModels.from_config(esc_config(lines_cfg))
    rng = np.random.default_rng(0)
    n = len(lines_cfg.names)
    thrusts = [rng.uniform(-40.0, 50.0, n) for _ in range(args.calls)]
    speeds = [rng.uniform(-350.0, 350.0, n) for _ in range(args.calls)]
    variants = {
        'paper lines, thrust -> input (plain Python, the package)': (lines.thrust_to_voltage,
                                                                     thrusts),
        'ESC model, thrust -> input (plain Python, the package)': (esc.thrust_to_voltage,
                                                                   thrusts),
        'paper lines, thrust -> input (numpy expressions)': (numpy_lines(lines), thrusts),
        'paper lines, thrust from speed (the package)': (lines.thrust_from_speed, speeds),
        'ESC model, thrust from speed (the package)': (esc.thrust_from_speed, speeds),
    }
    old = numba_lines(lines)
    if old is not None:
        variants['paper lines, thrust -> input (the numba kernel it replaced)'] = (old, thrusts)
    samples = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, (fn, inputs) in variants.items():
            samples[name].append(per_call(fn, inputs))
    median = {name: statistics.median(s) * 1e6 for name, s in samples.items()}
    print(f'{n} thrusters, median of {args.rounds} rounds x {args.calls} calls (us per call)')
    for name, value in median.items():
        print(f'  {value:7.2f}  {name}')
    paper = median['paper lines, thrust -> input (plain Python, the package)']
    ratio = median['ESC model, thrust -> input (plain Python, the package)'] / paper
    print(f'ESC / paper thrust -> input: {ratio:.2f}x (target <= 1.5x)')
    speed_ratio = (median['ESC model, thrust from speed (the package)']
                   / median['paper lines, thrust from speed (the package)'])
    print(f'ESC / paper thrust from speed: {speed_ratio:.2f}x')
    if old is not None:
        numba_kernel = median['paper lines, thrust -> input (the numba kernel it replaced)']
        print(f'plain Python / numba kernel (paper lines): {paper / numba_kernel:.2f}x')


if __name__ == '__main__':
    main()
