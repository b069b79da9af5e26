"""virtual_rig for ESC thrusters: a Blue Robotics-style bench sweep of the simulated ESC plant.

At one fixed supply voltage (a bench supply), the PWM pulse is swept from full reverse to
full forward; each point is an independent copy of the plant (sim.kind: esc) started
from rest in one vectorised ThrusterSimulation and left to settle, then the rig records
what the vendor's stand records: the ESC-telemetry speed as unsigned RPM, the supply
current, the thrust in kgf (signed) and power and efficiency derived. As in the vendor's
post-processing, points below ``zero_below_rpm`` are written as zeros. The text has the
columns of the shared tables (header with its leading spaces), so simulate -> fit_thruster
-> config round-trips and simulated tables compare with measured ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bluerobotics_table import COLUMNS, KGF, OPTIONAL_COLUMNS, BenchTable
from ..vehicle.thruster_config import EscPlantConfig
from ..models.esc_model import PwmMap
from ..plant.esc_plant import RPM_PER_RAD_S
from ..plant.simulation import ThrusterSimulation


@dataclass(frozen=True)
class EscRigSettings:
    pwm_step: float = 4.0          # us, as the vendor's sweep
    zero_below_rpm: float = 300.0  # the vendor's post-processing zeroes slower points
    thrust_noise: float = 0.0      # N, one sigma, on top of the model
    current_noise: float = 0.0     # A, one sigma
    seed: int = 0
    settle_tolerance: float = 1e-3  # rad/s per settle_chunk: settled
    settle_chunk: float = 0.25      # s
    max_settle_time: float = 60.0   # s

    def __post_init__(self):
        for name, ok, rule in (('pwm_step', self.pwm_step > 0.0, '> 0'),
                               ('zero_below_rpm', self.zero_below_rpm >= 0.0, '>= 0'),
                               ('thrust_noise', self.thrust_noise >= 0.0, '>= 0'),
                               ('current_noise', self.current_noise >= 0.0, '>= 0'),
                               ('settle_tolerance', self.settle_tolerance > 0.0, '> 0'),
                               ('settle_chunk', self.settle_chunk > 0.0, '> 0'),
                               ('max_settle_time', self.max_settle_time > 0.0, '> 0')):
            if not ok:
                raise ValueError(f'{name} must be {rule}, got {getattr(self, name)!r}')


@dataclass(frozen=True)
class EscSweep:
    table: BenchTable
    settle_time: float
    settled: bool


def pulses(pwm: PwmMap, step: float) -> np.ndarray:
    low, high = sorted((pwm.reverse, pwm.forward))
    count = int(np.floor((high - low) / step + 1e-9))
    return np.round(low + step * np.arange(count + 1), 9)


def sweep_esc(plant: EscPlantConfig, supply_voltage: float, pwm: PwmMap = PwmMap(),
              settings: EscRigSettings = EscRigSettings(), step: float = 1e-3,
              source: str = '<virtual rig>') -> EscSweep:
    """The steady state of every pulse of the sweep at ``supply_voltage`` (V)."""
    if not supply_voltage > 0.0:
        raise ValueError(f'supply voltage must be > 0 V, got {supply_voltage!r}')
    pwm_us = pulses(pwm, settings.pwm_step)
    seeds = np.random.SeedSequence(settings.seed).spawn(2)
    sim = ThrusterSimulation((plant,) * len(pwm_us), step=step,
                             seed=int(seeds[0].generate_state(1)[0]),
                             supply_voltage=supply_voltage)
    sim.set_voltage(pwm.to_input(pwm_us))
    settled = False
    previous = sim.speed
    chunk = max(settings.settle_chunk, 1.0 / plant.telemetry_rate)
    while sim.time < settings.max_settle_time:
        sim.advance_to(sim.time + chunk)
        speed = sim.speed
        change = np.max(np.abs(speed - previous))
        previous = speed
        if change < settings.settle_tolerance:
            settled = True
            break
    rng = np.random.default_rng(seeds[1])
    n = len(pwm_us)
    rpm = sim.measured_speed * RPM_PER_RAD_S
    current = np.abs(sim.current) + settings.current_noise * rng.standard_normal(n)
    thrust = sim.thrust + settings.thrust_noise * rng.standard_normal(n)
    slow = np.abs(rpm) < settings.zero_below_rpm
    rpm, current, thrust = (np.where(slow, 0.0, x) for x in (rpm, current, thrust))
    table = BenchTable(source=source, supply_voltage=float(supply_voltage), pwm_us=pwm_us,
                       rpm=rpm, current_a=np.maximum(current, 0.0), thrust_n=thrust,
                       lines=np.arange(2, n + 2))
    return EscSweep(table, sim.time, settled)


def format_bluerobotics_table(table: BenchTable) -> str:
    """The table as the vendor's CSV: unsigned RPM and current, kgf, power, efficiency."""
    names = [COLUMNS[k] for k in ('pwm', 'rpm', 'current', 'voltage')] + [
        OPTIONAL_COLUMNS[0], COLUMNS['force'], OPTIONAL_COLUMNS[1]]
    lines = [' ' + ', '.join(names)]
    for p, rpm, i, f in zip(table.pwm_us, table.rpm, table.current_a, table.thrust_n):
        power = table.supply_voltage * i
        kgf = f / KGF
        efficiency = abs(kgf) * 1000.0 / power if power > 0.0 else 0.0
        lines.append(f'{p:g},{abs(rpm):.6g},{i:.6g},{table.supply_voltage:g},{power:.6g},'
                     f'{kgf:.6g},{efficiency:.6g}')
    return '\n'.join(lines) + '\n'
