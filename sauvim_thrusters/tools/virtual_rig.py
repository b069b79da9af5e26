"""virtual_rig: the paper's test-rig sweep (Fig. 4-5) run on the driver's simulation.

For one thruster of a config, its simulated plant (``thrusters.<name>.sim.*``) is swept
from -10 V to +10 V at a low gain, a high gain (both with an untuned offset bias) and
the plant's own tuned gain and bias. At each voltage the rotor settles to steady state
and the rig records the thrust (blank in the force sensor's blind band), the Hall-sensor
shaft speed and the amplifier current, with measurement noise; the CSV is the format
of ``fit_thruster``, so simulate -> fit -> config can be checked end to end.

Every sweep point is an independent copy of the plant started from rest in one
vectorised ``ThrusterSimulation``: the steady state at a constant voltage is unique
(a stopped rotor stays stopped inside the dead zone, a turning one stops there), so
this equals a rig that waits at each step, and it is fast.

For an ESC thruster (``sim.kind: esc``) the rig is a Blue Robotics-style bench instead
(esc_rig.py): a PWM sweep at ``--supply-voltage`` written in the columns of the vendor's
tables (``--format bluerobotics``, the default for ESC plants).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass

import numpy as np

from ..identification.rig_data import RunData, format_rig_csv
from ..vehicle.config import ConfigError, load_config
from ..models import VOLTAGE_LIMIT
from ..vehicle.thruster_config import PlantConfig
from ..models.esc_model import PwmMap
from ..identification.esc_rig import EscRigSettings, format_bluerobotics_table, sweep_esc
from ..plant.simulation import ThrusterSimulation


@dataclass(frozen=True)
class RigSettings:
    """The sweep and the rig's sensors (defaults: shared/rig-data)."""

    low_gain_factor: float = 0.55    # low-gain run: this times the tuned gain
    high_gain_factor: float = 2.2    # high-gain run
    untuned_bias: float = 0.24       # V, offset bias of the low- and high-gain runs
    voltage_step: float = 0.5        # V
    thrust_noise: float = 1.5        # N, one sigma
    speed_noise: float = 0.4         # rad/s, one sigma, on a turning shaft
    current_noise: float = 0.05      # A, one sigma
    sensor_gap: float = 18.0         # N: the force sensor reads nothing below this
    seed: int = 0
    settle_tolerance: float = 1e-3   # rad/s per settle_chunk: the rotor counts as settled
    settle_chunk: float = 0.25       # s between settling checks
    max_settle_time: float = 120.0   # s

    def __post_init__(self):
        checks = (
            ('low_gain_factor', self.low_gain_factor > 0.0, '> 0'),
            ('high_gain_factor', self.high_gain_factor > 0.0, '> 0'),
            ('untuned_bias', abs(self.untuned_bias) <= VOLTAGE_LIMIT,
             f'within +/-{VOLTAGE_LIMIT:g} V'),
            ('voltage_step', 0.0 < self.voltage_step <= 2 * VOLTAGE_LIMIT,
             f'in (0, {2 * VOLTAGE_LIMIT:g}] V'),
            ('thrust_noise', self.thrust_noise >= 0.0, '>= 0'),
            ('speed_noise', self.speed_noise >= 0.0, '>= 0'),
            ('current_noise', self.current_noise >= 0.0, '>= 0'),
            ('sensor_gap', self.sensor_gap >= 0.0, '>= 0'),
            ('settle_tolerance', self.settle_tolerance > 0.0, '> 0'),
            ('settle_chunk', self.settle_chunk > 0.0, '> 0'),
            ('max_settle_time', self.max_settle_time > 0.0, '> 0'),
        )
        for name, ok, rule in checks:
            if not ok:
                raise ValueError(f'{name} must be {rule}, got {getattr(self, name)!r}')

    def voltages(self) -> np.ndarray:
        count = int(math.floor(2 * VOLTAGE_LIMIT / self.voltage_step + 1e-9))
        v = -VOLTAGE_LIMIT + self.voltage_step * np.arange(count + 1)
        return np.round(v, 9)


def rig_runs(plant: PlantConfig, settings: RigSettings) -> list[tuple[str, float, float]]:
    """(run name, gain, offset bias) of the three runs of the procedure."""
    g = plant.amplifier_gain
    return [('low_gain', settings.low_gain_factor * g, settings.untuned_bias),
            ('high_gain', settings.high_gain_factor * g, settings.untuned_bias),
            ('tuned', g, plant.offset_bias)]


@dataclass(frozen=True)
class SweepResult:
    runs: list[RunData]
    settle_time: float  # simulated seconds until every point settled
    settled: bool


def sweep(plant: PlantConfig, settings: RigSettings = RigSettings(), step: float = 1e-3,
          speed_window: float = 0.05, source: str = '<virtual rig>') -> SweepResult:
    """Run the three sweeps on the simulated plant; the measurements as RunData."""
    voltages = settings.voltages()
    runs = rig_runs(plant, settings)
    plants = tuple(dataclasses.replace(plant, amplifier_gain=gain, offset_bias=bias)
                   for _, gain, bias in runs for _ in voltages)
    seeds = np.random.SeedSequence(settings.seed).spawn(2)
    sim = ThrusterSimulation(plants, step=step, speed_window=speed_window,
                             seed=int(seeds[0].generate_state(1)[0]))
    sim.set_voltage(np.tile(voltages, len(runs)))
    chunk = max(settings.settle_chunk, sim.window)
    settled = False
    previous = sim.speed.copy()
    while sim.time < settings.max_settle_time:
        sim.advance_to(sim.time + chunk)
        change = np.max(np.abs(sim.speed - previous))
        previous = sim.speed.copy()
        if change < settings.settle_tolerance:
            settled = True
            break
    rng = np.random.default_rng(seeds[1])
    n = len(plants)
    measured = sim.measured_speed
    # A stopped shaft gives no Hall edges: its reading stays exactly zero.
    speed = np.where(measured != 0.0, measured + settings.speed_noise * rng.standard_normal(n),
                     0.0)
    current = sim.current + settings.current_noise * rng.standard_normal(n)
    thrust = sim.thrust + settings.thrust_noise * rng.standard_normal(n)
    thrust = np.where(np.abs(thrust) < settings.sensor_gap, np.nan, thrust)
    out = []
    lines = 2  # line 1 is the CSV header
    for k, (name, gain, bias) in enumerate(runs):
        part = slice(k * len(voltages), (k + 1) * len(voltages))
        out.append(RunData(name=name, source=source, gain=gain, offset_bias=bias,
                           lines=np.arange(lines, lines + len(voltages)), voltage=voltages,
                           thrust=thrust[part], speed=speed[part], current=current[part]))
        lines += len(voltages)
    return SweepResult(out, sim.time, settled)


def truth(plant: PlantConfig, settings: RigSettings = RigSettings()) -> dict[str, float]:
    """The true parameters, in the keys of shared/rig-data/*.truth.yaml."""
    r_f = plant.forward_thrust_coeff * plant.torque_constant / plant.forward_torque_coeff
    r_r = plant.reverse_thrust_coeff * plant.torque_constant / plant.reverse_torque_coeff
    out = {'I_max': plant.current_limit, 'i_f': plant.friction_current, 'r_f': r_f, 'r_r': r_r,
           'k_f': plant.forward_thrust_coeff, 'k_r': plant.reverse_thrust_coeff,
           'offset_bias_V': settings.untuned_bias, 'tuned_offset_bias_V': plant.offset_bias}
    for name, gain, _ in rig_runs(plant, settings):
        out[f'{name}_gain'] = gain
        out[f'{name}_deadzone_V'] = plant.friction_current / gain
        out[f'{name}_fwd_slope_N_per_V'] = r_f * gain
        out[f'{name}_rev_slope_N_per_V'] = r_r * gain
    return {k: float(v) for k, v in out.items()}


def _parser() -> argparse.ArgumentParser:
    d = RigSettings()
    p = argparse.ArgumentParser(
        prog='virtual_rig',
        description='Sweep one thruster of a config on the simulated test rig (the driver\'s '
                    'amplifier and rotor model, thrusters.<name>.sim.*) at a low gain, a high '
                    'gain and the tuned gain, and write the rig CSV that fit_thruster reads.',
        epilog='Example: virtual_rig --config config/sauvim.yaml --thruster surge_port '
               '-o surge_port_rig.csv && fit_thruster surge_port_rig.csv --thruster '
               'surge_port --yaml surge_port.yaml')
    p.add_argument('--config', required=True, help='ROS 2 params file, e.g. config/sauvim.yaml')
    p.add_argument('--thruster', required=True, help='thruster name in the config')
    p.add_argument('-o', '--output', default='-', help='CSV file to write (default: stdout)')
    p.add_argument('--truth', metavar='YAML',
                   help='also write the true parameters, in the keys of *.truth.yaml')
    p.add_argument('--low-gain-factor', type=float, default=d.low_gain_factor,
                   help='low-gain run at this times the tuned gain (default %(default)s)')
    p.add_argument('--high-gain-factor', type=float, default=d.high_gain_factor,
                   help='high-gain run at this times the tuned gain (default %(default)s)')
    p.add_argument('--untuned-bias', type=float, default=d.untuned_bias,
                   help='offset bias of the low- and high-gain runs, V (default %(default)s); '
                        'the tuned run has the plant\'s own')
    p.add_argument('--step', type=float, default=d.voltage_step,
                   help='voltage step of the sweep, V (default %(default)s)')
    p.add_argument('--thrust-noise', type=float, default=d.thrust_noise,
                   help='force sensor noise, N (1 sigma, default %(default)s)')
    p.add_argument('--speed-noise', type=float, default=d.speed_noise,
                   help='shaft speed noise on top of the Hall quantisation, rad/s '
                        '(default %(default)s)')
    p.add_argument('--current-noise', type=float, default=d.current_noise,
                   help='current measurement noise, A (default %(default)s)')
    p.add_argument('--sensor-gap', type=float, default=d.sensor_gap,
                   help='the force sensor reads nothing below this thrust, N '
                        '(default %(default)s)')
    p.add_argument('--seed', type=int, default=d.seed, help='noise seed (default %(default)s)')
    p.add_argument('--max-settle-time', type=float, default=d.max_settle_time,
                   help='give up settling after this many simulated seconds '
                        '(default %(default)s)')
    p.add_argument('--format', choices=('auto', 'rig', 'bluerobotics'), default='auto',
                   help='rig: the paper rig CSV (amplifier plants); bluerobotics: the Blue '
                        "Robotics bench-table columns (ESC plants); auto: the plant's own")
    p.add_argument('--supply-voltage', type=float, metavar='V',
                   help='ESC plants: bench supply voltage of the sweep (default: the '
                        "thruster's supply_voltage)")
    p.add_argument('--pwm-step', type=float, default=EscRigSettings().pwm_step,
                   help='ESC plants: PWM step of the sweep, us (default %(default)s)')
    return p


def _esc_main(args, cfg, plant) -> int:
    """The Blue Robotics-style sweep of an ESC plant (esc_rig.py)."""
    if args.format == 'rig':
        print(f"virtual_rig: error: thruster '{args.thruster}' has an ESC plant (sim.kind: "
              'esc); its sweep is written with --format bluerobotics', file=sys.stderr)
        return 2
    thruster = cfg.thrusters[cfg.names.index(args.thruster)]
    esc = getattr(thruster, 'esc', None)
    supply = args.supply_voltage if args.supply_voltage is not None else (
        esc.supply_voltage if esc is not None else None)
    if supply is None:
        print('virtual_rig: error: --supply-voltage is required (the thruster has no '
              'supply_voltage)', file=sys.stderr)
        return 2
    noise = {}  # the amplifier rig's noise defaults are not a bench table's
    for name in ('thrust_noise', 'current_noise'):
        if f'--{name.replace("_", "-")}' in (args.argv or []):
            noise[name] = getattr(args, name)
    try:
        settings = EscRigSettings(pwm_step=args.pwm_step, seed=args.seed,
                                  max_settle_time=args.max_settle_time, **noise)
        result = sweep_esc(plant, supply, esc.pwm if esc is not None else PwmMap(), settings,
                           step=1.0 / cfg.simulation_rate,
                           source=args.output if args.output != '-' else '<stdout>')
    except ValueError as err:
        print(f'virtual_rig: error: {err}', file=sys.stderr)
        return 2
    if not _write_sweep(args, result, format_bluerobotics_table(result.table)):
        return 2
    if args.output != '-':
        print(f'virtual_rig: {args.thruster}: {len(result.table.pwm_us)} points at '
              f'{supply:g} V, settled after {result.settle_time:g} s simulated -> '
              f'{args.output}', file=sys.stderr)
    return 0


def _write_sweep(args, result, text: str, truth_text: str | None = None) -> bool:
    """Warn if the sweep did not settle, write it (and the truth file); False on a write
    error, which is reported."""
    if not result.settled:
        print(f'virtual_rig: warning: some points had not settled after '
              f'{result.settle_time:g} s of simulated time', file=sys.stderr)
    try:
        if args.output == '-':
            sys.stdout.write(text)
        else:
            with open(args.output, 'w', encoding='utf-8') as f:
                f.write(text)
        if truth_text is not None:
            with open(args.truth, 'w', encoding='utf-8') as f:
                f.write(truth_text)
    except OSError as err:
        print(f'virtual_rig: error: cannot write: {err}', file=sys.stderr)
        return False
    return True


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        settings = RigSettings(
            low_gain_factor=args.low_gain_factor, high_gain_factor=args.high_gain_factor,
            untuned_bias=args.untuned_bias, voltage_step=args.step,
            thrust_noise=args.thrust_noise, speed_noise=args.speed_noise,
            current_noise=args.current_noise, sensor_gap=args.sensor_gap, seed=args.seed,
            max_settle_time=args.max_settle_time)
    except ValueError as err:
        print(f'virtual_rig: error: {err}', file=sys.stderr)
        return 2
    try:
        cfg = load_config(args.config, 'thruster_driver_node')
    except (ConfigError, OSError) as err:
        print(f'virtual_rig: error: {args.config}: {err}', file=sys.stderr)
        return 2
    if args.thruster not in cfg.names:
        print(f"virtual_rig: error: no thruster '{args.thruster}' in {args.config} "
              f"(thrusters: {', '.join(cfg.names)})", file=sys.stderr)
        return 2
    plant = cfg.thrusters[cfg.names.index(args.thruster)].plant
    if plant is None:
        print(f"virtual_rig: error: thruster '{args.thruster}' has no simulated plant "
              f'(thrusters.{args.thruster}.sim.*) in {args.config}', file=sys.stderr)
        return 2
    if plant.kind == 'esc':
        return _esc_main(args, cfg, plant)
    if args.format == 'bluerobotics':
        print(f"virtual_rig: error: thruster '{args.thruster}' has an amplifier plant; "
              '--format bluerobotics is for ESC plants (sim.kind: esc)', file=sys.stderr)
        return 2
    source = args.output if args.output != '-' else '<stdout>'
    result = sweep(plant, settings, step=1.0 / cfg.simulation_rate,
                   speed_window=cfg.speed_window, source=source)
    truth_text = (''.join(f'{key}: {value:.6g}\n' for key, value in truth(plant, settings).items())
                  if args.truth else None)
    if not _write_sweep(args, result, format_rig_csv(result.runs), truth_text):
        return 2
    if args.output != '-':
        print(f'virtual_rig: {args.thruster}: {sum(len(r.voltage) for r in result.runs)} points '
              f'({", ".join(r.name for r in result.runs)}), settled after '
              f'{result.settle_time:g} s simulated -> {args.output}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
