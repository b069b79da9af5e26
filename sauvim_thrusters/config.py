"""Typed, validated configuration shared by every node and tool.

The parameter schema lives here once: the nodes declare ROS parameters from it
(with descriptors), the tools read the same names from a ROS 2 parameter YAML
file. Per-thruster values are flattened as ``thrusters.<name>.<field>``; the
simulated plant of a thruster (only the driver needs it) sits under
``thrusters.<name>.sim.<field>``.

No rclpy import: this module is pure Python + numpy.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from .esc_model import EscCurve, PwmMap, curve_problem
from .geometry import AXES, Geometry, GeometryError

VOLTAGE_LIMIT = 10.0  # amplifier input range, V (paper: "bound by +/-10 V")

_NAME_RE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


class ConfigError(ValueError):
    """A configuration value is missing or invalid; ``param`` names it."""

    def __init__(self, param: str, problem: str):
        super().__init__(f"parameter '{param}': {problem}")
        self.param = param
        self.problem = problem


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ROS type, default (None = required), units, range."""

    name: str
    kind: str  # 'double', 'double_array', 'integer', 'bool', 'string', 'string_array'
    default: Any
    units: str
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    length: int | None = None  # fixed array length
    choices: tuple[str, ...] | None = None
    exclusive_min: bool = False  # value must be > min, not >= min


def _spec(*args, **kwargs) -> ParamSpec:
    return ParamSpec(*args, **kwargs)


GLOBAL_PARAMS: tuple[ParamSpec, ...] = (
    _spec('frame_id', 'string', 'base_link', '',
          'Vehicle body frame (FLU: x forward, y left, z up). Incoming wrenches must carry it '
          '(an empty frame_id is taken as this frame); outputs are stamped with it.',
          read_only=True),
    _spec('thruster_names', 'string_array', None, '',
          'Thruster names; the order of every per-thruster array and of the JointState names.',
          read_only=True),
    _spec('center_of_mass', 'double_array', [0.0, 0.0, 0.0], 'm',
          'Centre of mass in the vehicle frame; moments are taken about it. Changing it rebuilds '
          'the TCM live (manipulator, ballast and payload move it).', length=3),
    _spec('controlled_axes', 'string_array', list(AXES), '',
          'Body axes the allocator controls, a subset of surge, sway, heave, roll, pitch, yaw. '
          'Drop axes the vehicle is passively stable in.', read_only=True, choices=AXES),
    _spec('command_timeout', 'double', 0.5, 's',
          'Watchdog: with no fresh command for this long, outputs go to zero voltage.',
          min=0.01, max=60.0),
    _spec('command_max_age', 'double', 0.5, 's',
          'A command (cmd_wrench to the allocator, cmd_voltage to the driver) that waited '
          'longer than this between its arrival and its handling, because the node was held '
          'up, is skipped as stale and counted (stale_commands on /diagnostics). The default '
          'is the default command_timeout, past which the watchdogs trust no command. Lower, '
          'a held-up node goes sooner to the newest command, but an overloaded one skips even '
          'that and its watchdog trips.',
          min=0.001, max=60.0),
    # allocation
    _spec('allocation.objective', 'string', 'min_thrust', '',
          'Secondary objective among the exact solutions: min_thrust (weighted thrust norm) or '
          'min_power (electrical power weights from the thruster models).',
          choices=('min_thrust', 'min_power')),
    _spec('allocation.axis_weights', 'double_array', [1.0] * 6, '',
          'Priority weights of surge, sway, heave, roll, pitch, yaw in the wrench error when a '
          'command is beyond the thrusters (larger = served first).', min=1e-6, max=1e6, length=6),
    _spec('allocation.deadzone_avoidance', 'bool', False, '',
          'Use the nullspace so that no thruster is commanded strictly between 0 and its '
          'min_thrust while the wrench stays exact.'),
    _spec('allocation.use_availability', 'bool', True, '',
          'Take thruster capacities from the thrusters/availability topic (a health monitor) '
          'as well: effective capacity = min(thrusters.<name>.capacity, topic value).'),
    # simulation (thruster_driver_node)
    _spec('publish_rate', 'double', 100.0, 'Hz',
          'thruster_driver_node: rate of shaft_speed, true_thrust and motor_current.',
          min=1.0, max=5000.0, read_only=True),
    _spec('simulation_rate', 'double', 1000.0, 'Hz',
          'thruster_driver_node: fixed internal integration rate of the amplifier/rotor model.',
          min=100.0, max=20000.0, read_only=True),
    _spec('speed_window', 'double', 0.05, 's',
          'thruster_driver_node: Hall-sensor counting window of the shaft-speed measurement.',
          min=0.001, max=1.0, read_only=True),
    _spec('seed', 'integer', 0, '', 'thruster_driver_node: seed of the simulation noise.',
          min=0, read_only=True),
    _spec('watchdog_ramp_rate', 'double', 20.0, 'V/s',
          'thruster_driver_node: with no fresh voltage command for command_timeout, every '
          'amplifier input ramps to 0 V at this rate.', min=0.0, exclusive_min=True, max=1e6),
    _spec('watchdog_brake', 'bool', True, '',
          'thruster_driver_node: once the watchdog ramp reaches 0 V the amplifiers brake the '
          'rotors to a stop at their current limit (false: they coast).'),
    _spec('estimator.stale_timeout', 'double', 0.2, 's',
          'estimator_node: shaft speeds older than this make the wrench estimate stale.',
          min=0.001, max=60.0),
)

THRUSTER_PARAMS: tuple[ParamSpec, ...] = (
    _spec('model', 'string', 'lines', '',
          "Thruster model: 'lines', the paper's current-mode amplifier (thrust in two lines past "
          "a dead zone, the slope and dead-zone fields), or 'esc', an open-loop ESC thruster "
          '(T200 class) identified from bench tables (supply_voltage, pwm.*, esc.*). For an '
          'ESC thruster the line fields are optional: left out, they are derived from its '
          'curve at supply_voltage (full-throttle thrusts, least-squares lines and k).',
          choices=('lines', 'esc'), read_only=True),
    _spec('position', 'double_array', None, 'm', 'Thruster position in the vehicle frame.',
          length=3),
    _spec('direction', 'double_array', None, '',
          'Unit vector of positive (forward) thrust in the vehicle frame.', length=3),
    _spec('max_forward_thrust', 'double', None, 'N', 'Largest forward thrust allowed.',
          min=0.0, exclusive_min=True),
    _spec('max_reverse_thrust', 'double', None, 'N', 'Largest reverse thrust allowed (positive).',
          min=0.0, exclusive_min=True),
    _spec('forward_slope', 'double', None, 'N/V',
          'Thrust per volt of the forward linear region (paper Fig. 5).', min=0.0,
          exclusive_min=True),
    _spec('reverse_slope', 'double', None, 'N/V',
          'Thrust per volt of the reverse linear region (paper Fig. 5).', min=0.0,
          exclusive_min=True),
    _spec('forward_deadzone', 'double', None, 'V',
          'Input voltage where forward thrust starts (extrapolated line crosses zero).',
          min=0.0, max=VOLTAGE_LIMIT),
    _spec('reverse_deadzone', 'double', None, 'V',
          'Magnitude of the input voltage where reverse thrust starts.', min=0.0,
          max=VOLTAGE_LIMIT),
    _spec('voltage_offset', 'double', 0.0, 'V',
          'Added to every voltage command; cancels the amplifier offset bias.',
          min=-VOLTAGE_LIMIT, max=VOLTAGE_LIMIT),
    _spec('forward_thrust_coeff', 'double', None, 'N/(rad/s)^2',
          'k_fwd in T = k w|w| for w >= 0 (paper Fig. 6).', min=0.0, exclusive_min=True),
    _spec('reverse_thrust_coeff', 'double', None, 'N/(rad/s)^2',
          'k_rev in T = k w|w| for w < 0 (paper Fig. 6).', min=0.0, exclusive_min=True),
    _spec('min_thrust', 'double', 0.0, 'N',
          'Dead-band edge for allocation.deadzone_avoidance: commanded thrust is 0 or at least '
          'this much in either direction.', min=0.0),
    _spec('weight', 'double', 1.0, '',
          'Weight of this thruster in the min_thrust objective (larger = used less).',
          min=0.0, exclusive_min=True),
    _spec('capacity', 'double', 1.0, '',
          'Available fraction of the thrust range: 1 healthy, 0 disabled, between derated.',
          min=0.0, max=1.0),
    _spec('time_constant', 'double', 0.1, 's',
          'Shaft-speed time constant for small steps about max forward thrust, J / (2 k_q '
          'w_max); the fault detector\'s expected-response model scales it with speed (the '
          'rotor settles faster the faster it turns).', min=0.0, exclusive_min=True, max=10.0),
)

# ESC thrusters (thrusters.<name>.model: esc), see esc_model.py and docs/esc_thrusters.md.
ESC_PARAMS: tuple[ParamSpec, ...] = (
    _spec('supply_voltage', 'double', None, 'V',
          'ESC thruster: nominal supply (battery) voltage its model is evaluated at.',
          min=0.0, exclusive_min=True, max=100.0),
    _spec('pwm.neutral', 'double', 1500.0, 'us', 'ESC thruster: pulse width at 0 V (stop).',
          min=500.0, max=2500.0, read_only=True),
    _spec('pwm.forward', 'double', 1900.0, 'us',
          'ESC thruster: pulse width at +10 V, full forward throttle (below pwm.neutral for '
          'a reversed ESC).', min=500.0, max=2500.0, read_only=True),
    _spec('pwm.reverse', 'double', 1100.0, 'us',
          'ESC thruster: pulse width at -10 V, full reverse throttle.', min=500.0, max=2500.0,
          read_only=True),
    _spec('esc.supply_voltages', 'double_array', None, 'V',
          'ESC thruster: supply voltages of the speed_table rows, increasing (fit_thruster).',
          min=0.0, max=100.0, read_only=True),
    _spec('esc.input_knots', 'double_array', None, 'V',
          'ESC thruster: normalised inputs of the speed_table columns, -10 to +10 V.',
          min=-VOLTAGE_LIMIT, max=VOLTAGE_LIMIT, read_only=True),
    _spec('esc.speed_table', 'double_array', None, 'rad/s',
          'ESC thruster: measured shaft speed per supply (row) and input knot (column), row '
          'after row.', read_only=True),
    _spec('esc.forward_thrust_curve', 'double_array', None, 'N/(rad/s)^2, N/(rad/s)^3',
          'ESC thruster: [c2, c3] of T = c2 w^2 + c3 w^3 for w >= 0.', length=2,
          read_only=True),
    _spec('esc.reverse_thrust_curve', 'double_array', None, 'N/(rad/s)^2, N/(rad/s)^3',
          'ESC thruster: [c2, c3] of T = -(c2 w^2 + c3 |w|^3) for w < 0.', length=2,
          read_only=True),
)
# Line fields an ESC thruster may leave out (derived from its curve, see esc_line_fields).
ESC_DERIVED_FIELDS = ('max_forward_thrust', 'max_reverse_thrust', 'forward_slope',
                      'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
                      'forward_thrust_coeff', 'reverse_thrust_coeff')

# Fault detection in estimator_node (fault_detection.FaultDetector).
DETECTOR_PARAMS: tuple[ParamSpec, ...] = (
    _spec('estimator.detection_time', 'double', 0.1, 's',
          'A fault signature must persist this long before the thruster is flagged.',
          min=0.0, max=10.0),
    _spec('estimator.command_lag', 'double', 0.25, 's',
          'Longest a command may take to reach the amplifier (a stalled driver process): a '
          'stopped or reversed shaft counts only once the command has asked for that speed '
          'this long.', min=0.0, max=10.0),
    _spec('estimator.recovery_time', 'double', 2.0, 's',
          'A flagged thruster is reinstated only after it has behaved (commanded, speed as '
          'expected) for this long.', min=0.0, max=600.0),
    _spec('estimator.speed_tolerance', 'double', 0.1, '',
          'Relative shaft-speed error accepted as model error (fraction of the expected speed).',
          min=0.0, max=1.0),
    _spec('estimator.speed_noise', 'double', 2.0, 'rad/s',
          'Absolute shaft-speed error accepted as sensor noise and quantisation.',
          min=0.0, exclusive_min=True, max=1000.0),
    _spec('estimator.timing_tolerance', 'double', 0.03, 's',
          'Uncertainty of when a command reached the amplifier; times the expected rate of '
          'change of the speed reading it widens the tolerance during transients.',
          min=0.0, max=1.0),
    _spec('estimator.frozen_time', 'double', 0.2, 's',
          'A nonzero speed reading unchanged for this long while it disagrees with the '
          'command counts as a frozen Hall sensor.', min=0.0, exclusive_min=True, max=60.0),
    _spec('estimator.efficiency_window', 'double', 1.0, 's',
          'Forgetting time of the efficiency estimate (measured / expected steady thrust).',
          min=0.01, max=600.0),
    _spec('estimator.degraded_efficiency', 'double', 0.8, '',
          'Efficiency estimate below which a thruster is flagged degraded.', min=0.0, max=1.0),
    _spec('estimator.recovered_efficiency', 'double', 0.9, '',
          'Efficiency estimate a degraded thruster must regain to be reinstated (hysteresis).',
          min=0.0, max=1.0),
    _spec('estimator.failed_efficiency', 'double', 0.2, '',
          'Efficiency estimate below which a thruster is flagged failed.', min=0.0, max=1.0),
)
GLOBAL_PARAMS += DETECTOR_PARAMS

# The simulated vehicle battery (thruster_driver_node, battery.py); it supplies the ESC plants.
LI_ION_4S_OCV = (16.8, 16.24, 15.92, 15.68, 15.48, 15.28, 15.16, 15.0, 14.8, 14.4, 13.0)
BATTERY_PARAMS: tuple[ParamSpec, ...] = (
    _spec('battery.capacity', 'double', 18.0, 'Ah', 'Simulated battery: charge when full.',
          min=0.0, exclusive_min=True, max=1e5, read_only=True),
    _spec('battery.ocv_curve', 'double_array', list(LI_ION_4S_OCV), 'V',
          'Simulated battery: open-circuit voltage at equally spaced charge used, from full '
          '(first) to empty (last), non-increasing; linear in between (default: 4S Li-ion).',
          min=0.0, max=1000.0, read_only=True),
    _spec('battery.internal_resistance', 'double', 0.03, 'ohm',
          'Simulated battery: internal plus wiring resistance; the voltage sags by it times '
          'the total current of the thrusters.', min=0.0, max=10.0, read_only=True),
    _spec('battery.initial_charge', 'double', 1.0, '',
          'Simulated battery: state of charge at start-up (1 full, 0 empty).', min=0.0,
          max=1.0, read_only=True),
    _spec('battery.fixed_voltage', 'double', 0.0, 'V',
          'Simulated battery: above 0, a fixed supply (bench supply or tether) at this voltage '
          'with no sag and no drain instead of the battery.', min=0.0, max=1000.0,
          read_only=True),
    _spec('battery.cells', 'integer', 4, '', 'Simulated battery: cells in series (the '
          'cell_voltage of battery_state).', min=1, max=1000, read_only=True),
    _spec('battery.publish_rate', 'double', 10.0, 'Hz',
          'thruster_driver_node: rate of battery_state (when a thruster has sim.kind esc).',
          min=0.1, max=1000.0, read_only=True),
)
GLOBAL_PARAMS += BATTERY_PARAMS

# Supply compensation in allocator_node (supply.py): ESC thrusters at the battery_state voltage.
SUPPLY_PARAMS: tuple[ParamSpec, ...] = (
    _spec('supply.compensation', 'bool', True, '',
          'allocator_node: convert ESC thrusters\' thrusts to inputs (and bound them) at the '
          'battery_state voltage; false: always at thrusters.<name>.supply_voltage.'),
    _spec('supply.stale_timeout', 'double', 1.0, 's',
          'allocator_node: a battery_state reading older than this is stale and the nominal '
          'supply_voltage is used until a fresh one arrives (counted on /diagnostics).',
          min=0.01, max=600.0),
    _spec('supply.min_voltage', 'double', 0.0, 'V',
          'allocator_node: battery_state voltages below this are rejected as implausible; 0: '
          'the lowest supply the ESC models cover (their measured range less 1 V).',
          min=0.0, max=1000.0),
    _spec('supply.max_voltage', 'double', 0.0, 'V',
          'allocator_node: battery_state voltages above this are rejected as implausible; 0: '
          'the highest supply the ESC models cover (their measured range plus 1 V).',
          min=0.0, max=1000.0),
)
GLOBAL_PARAMS += SUPPLY_PARAMS

# The simulated hardware is built once at start-up (and is hardware to the other nodes):
# its true parameters are read-only.
PLANT_PARAMS: tuple[ParamSpec, ...] = (
    _spec('amplifier_gain', 'double', None, 'A/V', 'Current-mode amplifier gain G.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('offset_bias', 'double', 0.0, 'V', 'Amplifier input offset bias b: i = G (v + b).',
          min=-VOLTAGE_LIMIT, max=VOLTAGE_LIMIT, read_only=True),
    _spec('current_limit', 'double', None, 'A', 'Amplifier current limit.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('friction_current', 'double', None, 'A',
          'Static friction as a current; input dead zone = friction_current / amplifier_gain.',
          min=0.0, read_only=True),
    _spec('torque_constant', 'double', 1.0, 'N m/A',
          'Motor torque per amp at the propeller shaft.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('forward_torque_coeff', 'double', None, 'N m/(rad/s)^2',
          'Propeller load torque coefficient for w >= 0.', min=0.0, exclusive_min=True,
          read_only=True),
    _spec('reverse_torque_coeff', 'double', None, 'N m/(rad/s)^2',
          'Propeller load torque coefficient for w < 0.', min=0.0, exclusive_min=True,
          read_only=True),
    _spec('forward_thrust_coeff', 'double', None, 'N/(rad/s)^2', 'True k_fwd of the propeller.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('reverse_thrust_coeff', 'double', None, 'N/(rad/s)^2', 'True k_rev of the propeller.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('rotor_inertia', 'double', None, 'kg m^2', 'Rotor and entrained water inertia J.',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('hall_pulses_per_rev', 'integer', 24, '', 'Hall-sensor edges per motor revolution.',
          min=1, max=100000, read_only=True),
    _spec('gear_ratio', 'double', 20.0, '', 'Motor revolutions per propeller revolution.',
          min=0.0, exclusive_min=True, read_only=True),
)

PLANT_KIND = _spec('kind', 'string', 'amplifier', '',
                   "Simulated plant: 'amplifier', the paper's current-mode amplifier, rotor and "
                   "Hall sensor (the fields above), or 'esc', an open-loop ESC, brushless motor "
                   'and propeller on the battery with ESC eRPM telemetry (ESC_PLANT_PARAMS, '
                   'docs/esc_plant.md).', choices=('amplifier', 'esc'), read_only=True)
# sim.kind: esc (esc_plant.py, docs/esc_plant.md); rotor_inertia is shared with the amplifier.
ESC_PLANT_PARAMS: tuple[ParamSpec, ...] = (
    PLANT_KIND,
    _spec('back_emf_constant', 'double', None, 'V s/rad',
          'ESC plant: motor back-EMF constant k_e (= torque constant, N m/A).',
          min=0.0, exclusive_min=True, read_only=True),
    _spec('winding_resistance', 'double', None, 'ohm',
          'ESC plant: motor winding plus ESC switch resistance R.', min=0.0, exclusive_min=True,
          read_only=True),
    _spec('idle_current', 'double', 0.0, 'A',
          'ESC plant: supply current the ESC draws on top of the motor while it drives.',
          min=0.0, max=100.0, read_only=True),
    _spec('forward_deadband', 'double', None, 'V',
          'ESC plant: input below which the ESC does not drive forward.', min=0.0,
          max=VOLTAGE_LIMIT, exclusive_min=True, read_only=True),
    _spec('reverse_deadband', 'double', None, 'V',
          'ESC plant: input magnitude below which the ESC does not drive in reverse.',
          min=0.0, max=VOLTAGE_LIMIT, exclusive_min=True, read_only=True),
    _spec('duty_supplies', 'double_array', None, 'V',
          'ESC plant: supply voltages of the duty-table rows, increasing; the duty is linear '
          'in the supply between them and held outside.', min=0.0, max=100.0,
          read_only=True),
    _spec('forward_duty', 'double_array', None, '',
          'ESC plant: duty (0..1) at equally spaced throttle from forward_deadband to +10 V, '
          'one row per duty_supplies entry, row after row, non-decreasing.', min=0.0, max=1.0,
          read_only=True),
    _spec('reverse_duty', 'double_array', None, '',
          'ESC plant: duty (0..1) from reverse_deadband to -10 V, as forward_duty.', min=0.0,
          max=1.0, read_only=True),
    _spec('forward_load_torque', 'double_array', None, 'N m/(rad/s)^2, N m/(rad/s)^3',
          'ESC plant: [q2, q3] of the propeller torque Q = q2 w^2 + q3 w^3 for w >= 0.',
          length=2, min=0.0, read_only=True),
    _spec('reverse_load_torque', 'double_array', None, 'N m/(rad/s)^2, N m/(rad/s)^3',
          'ESC plant: [q2, q3] of Q = -(q2 w^2 + q3 |w|^3) for w < 0.', length=2, min=0.0,
          read_only=True),
    _spec('forward_thrust_curve', 'double_array', None, 'N/(rad/s)^2, N/(rad/s)^3',
          'ESC plant: true [c2, c3] of T = c2 w^2 + c3 w^3 for w >= 0.', length=2, min=0.0,
          read_only=True),
    _spec('reverse_thrust_curve', 'double_array', None, 'N/(rad/s)^2, N/(rad/s)^3',
          'ESC plant: true [c2, c3] of T = -(c2 w^2 + c3 |w|^3) for w < 0.', length=2,
          min=0.0, read_only=True),
    _spec('pole_pairs', 'integer', 7, '', 'ESC plant: motor pole pairs (eRPM = pole_pairs x '
          'RPM).', min=1, max=100, read_only=True),
    _spec('telemetry_rate', 'double', 100.0, 'Hz',
          'ESC plant: rate of the ESC eRPM telemetry; each reading is the mean speed over '
          'the last period, from commutation timing.', min=1.0, max=10000.0, read_only=True),
    _spec('erpm_resolution', 'double', 100.0, 'eRPM',
          'ESC plant: quantum of the reported eRPM (100 in KISS/BLHeli telemetry).', min=0.0,
          exclusive_min=True, max=100000.0, read_only=True),
)

PLANT_PREFIX = 'sim.'


def thruster_param(name: str, field_name: str) -> str:
    return f'thrusters.{name}.{field_name}'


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


@dataclass(frozen=True)
class DetectorConfig:
    """The ``estimator.*`` fault-detection parameters (DETECTOR_PARAMS), without the prefix."""

    detection_time: float
    command_lag: float
    recovery_time: float
    speed_tolerance: float
    speed_noise: float
    timing_tolerance: float
    frozen_time: float
    efficiency_window: float
    degraded_efficiency: float
    recovered_efficiency: float
    failed_efficiency: float

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'DetectorConfig':
        """From validated ``estimator.*`` values; ConfigError if the thresholds are unordered."""
        d = DetectorConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                              for spec in DETECTOR_PARAMS})
        if not d.failed_efficiency < d.degraded_efficiency < d.recovered_efficiency:
            raise ConfigError('estimator.degraded_efficiency',
                              'needs failed_efficiency < degraded_efficiency < '
                              f'recovered_efficiency, got {d.failed_efficiency:g}, '
                              f'{d.degraded_efficiency:g}, {d.recovered_efficiency:g}')
        return d

    def to_parameters(self) -> dict[str, float]:
        return {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in DETECTOR_PARAMS}


@dataclass(frozen=True)
class BatteryConfig:
    """The ``battery.*`` parameters (BATTERY_PARAMS), without the prefix."""

    capacity: float = 18.0
    ocv_curve: tuple[float, ...] = LI_ION_4S_OCV
    internal_resistance: float = 0.03
    initial_charge: float = 1.0
    fixed_voltage: float = 0.0
    cells: int = 4
    publish_rate: float = 10.0

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'BatteryConfig':
        """From validated ``battery.*`` values; ConfigError if the curve is not usable."""
        b = BatteryConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                             for spec in BATTERY_PARAMS})
        curve = tuple(b.ocv_curve)
        if len(curve) < 2:
            raise ConfigError('battery.ocv_curve', 'needs at least 2 voltages (full, empty)')
        if any(b2 > a for a, b2 in zip(curve, curve[1:])):
            raise ConfigError('battery.ocv_curve', 'must not rise as charge is used (full '
                                                   f'first, empty last), got {list(curve)}')
        return replace(b, ocv_curve=curve)

    def to_parameters(self) -> dict[str, Any]:
        p = {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in BATTERY_PARAMS}
        p['battery.ocv_curve'] = list(self.ocv_curve)
        return p


@dataclass(frozen=True)
class SupplyConfig:
    """The ``supply.*`` parameters (SUPPLY_PARAMS), without the prefix."""

    compensation: bool = True
    stale_timeout: float = 1.0
    min_voltage: float = 0.0
    max_voltage: float = 0.0

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'SupplyConfig':
        c = SupplyConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                            for spec in SUPPLY_PARAMS})
        if c.min_voltage > 0.0 and c.max_voltage > 0.0 and c.max_voltage <= c.min_voltage:
            raise ConfigError('supply.max_voltage', f'{c.max_voltage:g} V must be above '
                                                    f'supply.min_voltage ({c.min_voltage:g} V)')
        return c

    def to_parameters(self) -> dict[str, Any]:
        return {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in SUPPLY_PARAMS}


@dataclass(frozen=True)
class SystemConfig:
    frame_id: str
    center_of_mass: tuple[float, float, float]
    controlled_axes: tuple[str, ...]
    command_timeout: float
    command_max_age: float
    objective: str
    axis_weights: tuple[float, ...]
    deadzone_avoidance: bool
    publish_rate: float
    simulation_rate: float
    speed_window: float
    seed: int
    watchdog_ramp_rate: float
    watchdog_brake: bool
    stale_timeout: float
    thrusters: tuple[ThrusterConfig, ...]
    geometry: Geometry = field(compare=False, repr=False)
    detector: DetectorConfig = field(default_factory=lambda: DetectorConfig.from_values(
        {spec.name: spec.default for spec in DETECTOR_PARAMS}))
    use_availability: bool = True
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    supply: SupplyConfig = field(default_factory=SupplyConfig)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    def column(self, attr: str) -> np.ndarray:
        """One per-thruster field as an array in thruster order."""
        return np.array([getattr(t, attr) for t in self.thrusters], dtype=float)

    def require_plants(self) -> tuple[PlantConfig, ...]:
        missing = [t.name for t in self.thrusters if t.plant is None]
        if missing:
            raise ConfigError(thruster_param(missing[0], PLANT_PREFIX + 'amplifier_gain'),
                              'the simulated plant (thrusters.<name>.sim.*) is required by '
                              f'thruster_driver_node; missing for {", ".join(missing)}')
        return tuple(t.plant for t in self.thrusters)

    def with_values(self, changes: Mapping[str, Any]) -> 'SystemConfig':
        """A new validated config with some parameters changed (ConfigError if invalid)."""
        params = self.to_parameters()
        params.update(changes)
        return SystemConfig.from_parameters(params)

    def to_parameters(self) -> dict[str, Any]:
        """Flat parameter dict that ``from_parameters`` turns back into this config."""
        p: dict[str, Any] = {
            'frame_id': self.frame_id,
            'thruster_names': list(self.names),
            'center_of_mass': list(self.center_of_mass),
            'controlled_axes': list(self.controlled_axes),
            'command_timeout': self.command_timeout,
            'command_max_age': self.command_max_age,
            'allocation.objective': self.objective,
            'allocation.axis_weights': list(self.axis_weights),
            'allocation.deadzone_avoidance': self.deadzone_avoidance,
            'allocation.use_availability': self.use_availability,
            'publish_rate': self.publish_rate,
            'simulation_rate': self.simulation_rate,
            'speed_window': self.speed_window,
            'seed': self.seed,
            'watchdog_ramp_rate': self.watchdog_ramp_rate,
            'watchdog_brake': self.watchdog_brake,
            'estimator.stale_timeout': self.stale_timeout,
        }
        p.update(self.detector.to_parameters())
        p.update(self.battery.to_parameters())
        p.update(self.supply.to_parameters())
        for t in self.thrusters:
            for spec in THRUSTER_PARAMS:
                value = getattr(t, spec.name)
                p[thruster_param(t.name, spec.name)] = list(value) if spec.length else value
            if t.esc is not None:
                p.update(esc_parameters(t.name, t.esc))
                for f in t.esc.derived:
                    del p[thruster_param(t.name, f)]
            if t.plant is not None:
                specs = PLANT_PARAMS if t.plant.kind == 'amplifier' else (
                    ESC_PLANT_PARAMS + tuple(s for s in PLANT_PARAMS if s.name == 'rotor_inertia'))
                for spec in specs + ((PLANT_KIND,) if t.plant.kind == 'amplifier' else ()):
                    value = getattr(t.plant, spec.name)
                    p[thruster_param(t.name, PLANT_PREFIX + spec.name)] = (
                        list(value) if isinstance(value, tuple) else value)
        return p

    @staticmethod
    def from_parameters(params: Mapping[str, Any]) -> 'SystemConfig':
        """Validate a flat parameter dict and build the config; ConfigError names the field."""
        g = {spec.name: _read(params, spec.name, spec) for spec in GLOBAL_PARAMS}
        names = g['thruster_names']
        if not names:
            raise ConfigError('thruster_names', 'must list at least one thruster')
        for name in names:
            if not _NAME_RE.match(name):
                raise ConfigError('thruster_names',
                                  f"'{name}' is not a valid name (letters, digits, _; "
                                  'starting with a letter)')
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError('thruster_names', f'duplicate name(s): {", ".join(duplicates)}')
        axes = g['controlled_axes']
        if not axes:
            raise ConfigError('controlled_axes', 'must name at least one axis')
        if len(set(axes)) != len(axes):
            raise ConfigError('controlled_axes', 'lists an axis twice')
        axes = tuple(a for a in AXES if a in axes)  # canonical order
        thrusters = tuple(_read_thruster(params, name) for name in names)
        com = tuple(g['center_of_mass'])
        try:
            geometry = Geometry(np.array([t.position for t in thrusters]),
                                np.array([t.direction for t in thrusters]),
                                np.array(com), axes)
        except GeometryError as err:
            raise ConfigError('thrusters', str(err)) from None
        return SystemConfig(
            frame_id=g['frame_id'], center_of_mass=com, controlled_axes=axes,
            command_timeout=g['command_timeout'], command_max_age=g['command_max_age'],
            objective=g['allocation.objective'],
            axis_weights=tuple(g['allocation.axis_weights']),
            deadzone_avoidance=g['allocation.deadzone_avoidance'],
            publish_rate=g['publish_rate'], simulation_rate=g['simulation_rate'],
            speed_window=g['speed_window'], seed=g['seed'],
            watchdog_ramp_rate=g['watchdog_ramp_rate'], watchdog_brake=g['watchdog_brake'],
            stale_timeout=g['estimator.stale_timeout'], thrusters=thrusters, geometry=geometry,
            detector=DetectorConfig.from_values(g), battery=BatteryConfig.from_values(g),
            supply=SupplyConfig.from_values(g),
            use_availability=g['allocation.use_availability'])


def _read_thruster(params: Mapping[str, Any], name: str) -> ThrusterConfig:
    specs = {spec.name: spec for spec in THRUSTER_PARAMS}
    model = _read(params, thruster_param(name, 'model'), specs['model'])
    esc = _read_esc(params, name) if model == 'esc' else None
    derived = esc_line_fields(esc) if esc is not None else {}
    values = {spec.name: _read(params, thruster_param(name, spec.name), spec,
                               derived.get(spec.name)) for spec in THRUSTER_PARAMS}
    del values['model']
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
    v = {spec.name: _read(params, thruster_param(name, spec.name), spec) for spec in ESC_PARAMS}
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
    if _read(params, thruster_param(name, PLANT_PREFIX + 'kind'), PLANT_KIND) == 'esc':
        return _read_esc_plant(params, name)
    keys = {spec.name: thruster_param(name, PLANT_PREFIX + spec.name) for spec in PLANT_PARAMS}
    required = [spec for spec in PLANT_PARAMS if spec.default is None]
    if not any(params.get(keys[spec.name]) is not None for spec in required):
        return None
    values = {spec.name: _read(params, keys[spec.name], spec) for spec in PLANT_PARAMS}
    return PlantConfig(**values)


def _read_esc_plant(params: Mapping[str, Any], name: str) -> EscPlantConfig:
    def key(field_name):
        return thruster_param(name, PLANT_PREFIX + field_name)
    values = {spec.name: _read(params, key(spec.name), spec) for spec in ESC_PLANT_PARAMS}
    inertia = next(spec for spec in PLANT_PARAMS if spec.name == 'rotor_inertia')
    values['rotor_inertia'] = _read(params, key('rotor_inertia'), inertia)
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


def _read(params: Mapping[str, Any], key: str, spec: ParamSpec, fallback: Any = None) -> Any:
    value = params.get(key)
    if value is None and fallback is not None:
        value = fallback
    if value is None:
        if spec.default is None:
            raise ConfigError(key, 'is required but not set')
        value = spec.default
    return _check(key, spec, value)


def _check(key: str, spec: ParamSpec, value: Any) -> Any:
    kind = spec.kind
    if kind == 'string':
        if not isinstance(value, str):
            raise ConfigError(key, f'must be a string, got {value!r}')
        if spec.choices and value not in spec.choices:
            raise ConfigError(key, f"'{value}' is not one of {', '.join(spec.choices)}")
        if spec.name == 'frame_id' and not value:
            raise ConfigError(key, 'must not be empty')
        return value
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ConfigError(key, f'must be true or false, got {value!r}')
        return value
    if kind == 'string_array':
        if isinstance(value, str) or not isinstance(value, Iterable):
            raise ConfigError(key, f'must be a list of strings, got {value!r}')
        items = list(value)
        if not all(isinstance(v, str) for v in items):
            raise ConfigError(key, f'must be a list of strings, got {items!r}')
        if spec.choices:
            bad = [v for v in items if v not in spec.choices]
            if bad:
                raise ConfigError(key, f"unknown value(s) {', '.join(bad)}; allowed: "
                                       f"{', '.join(spec.choices)}")
        return items
    if kind == 'double_array':
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise ConfigError(key, f'must be a list of numbers, got {value!r}')
        items = [_number(key, v) for v in value]
        if spec.length is not None and len(items) != spec.length:
            raise ConfigError(key, f'must have {spec.length} elements, got {len(items)}')
        for v in items:
            _check_range(key, spec, v)
        return items
    if kind == 'integer':
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(key, f'must be an integer, got {value!r}')
        _check_range(key, spec, int(value))
        return int(value)
    if kind == 'double':
        v = _number(key, value)
        _check_range(key, spec, v)
        return v
    raise AssertionError(f'unknown parameter kind {kind}')


def _number(key: str, value: Any) -> float:
    """A double parameter's value: an integer is taken as that double (``1`` as ``1.0``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(key, f'must be a number, got {value!r}')
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any double
        raise ConfigError(key, f'is out of range, got {value}') from None
    if not math.isfinite(v):
        raise ConfigError(key, f'must be finite, got {v}')
    return v


def _check_range(key: str, spec: ParamSpec, v: float) -> None:
    if spec.min is not None:
        if spec.exclusive_min and v <= spec.min:
            raise ConfigError(key, f'must be > {spec.min:g}, got {v:g}')
        if v < spec.min:
            raise ConfigError(key, f'must be >= {spec.min:g}, got {v:g}')
    if spec.max is not None and v > spec.max:
        raise ConfigError(key, f'must be <= {spec.max:g}, got {v:g}')


def all_specs(names: Iterable[str]) -> list[tuple[str, ParamSpec]]:
    """Every parameter (full name, spec) for these thruster names, in declaration order."""
    out = [(spec.name, spec) for spec in GLOBAL_PARAMS]
    for name in names:
        out += [(thruster_param(name, spec.name), spec) for spec in THRUSTER_PARAMS]
        out += [(thruster_param(name, spec.name), spec) for spec in ESC_PARAMS]
        out += [(thruster_param(name, PLANT_PREFIX + spec.name), spec)
                for spec in PLANT_PARAMS + ESC_PLANT_PARAMS]
    return out


# Parameters rclpy itself declares or reads on every node: never a typo of ours.
ROS_OWN_PARAMS = ('use_sim_time', 'start_type_description_service')

# The driver's fault injection: the kinds simulation.Fault takes (simulation.FAULT_DESCRIPTIONS).
FAULT_KINDS = ('none', 'stuck', 'efficiency', 'hall_dead', 'hall_frozen', 'reversed',
               'current_limit')

# Parameters one node declares beyond the schema (the config does not read them): the one
# list of them, so that a shared params file may set them (never an unknown key) and the
# tools check their types as that node does. Full name: prefix ('<name>': each thruster)
# + spec name.
NODE_ONLY_PARAMS: tuple[tuple[str, str, ParamSpec], ...] = (
    ('thruster_driver_node', 'faults.<name>.',
     _spec('kind', 'string', 'none', '', 'Injected fault (runtime): ' + ', '.join(FAULT_KINDS),
           choices=FAULT_KINDS)),
    ('thruster_driver_node', 'faults.<name>.',
     _spec('value', 'double', 1.0, '', 'Fraction for the efficiency and current_limit faults.',
           min=0.0, max=1.0)),
    ('thruster_markers_node', 'markers.',
     _spec('length_per_newton', 'double', 0.0, 'm/N',
           'Arrow length per newton of thrust; 0 = automatic.', min=0.0, max=10.0)),
    ('thruster_markers_node', 'markers.',
     _spec('rate', 'double', 10.0, 'Hz', 'Rate at which thrusters/markers is republished.',
           min=0.5, max=100.0, read_only=True)),
)


def node_only_specs(names: Iterable[str],
                    node_name: str | None = None) -> list[tuple[str, ParamSpec]]:
    """The node-only parameters (full name, spec) for these thrusters, of one node or all."""
    out = []
    for node, prefix, spec in NODE_ONLY_PARAMS:
        if node_name is None or node == node_name:
            for full_prefix in ([prefix.replace('<name>', n) for n in names]
                                if '<name>' in prefix else [prefix]):
                out.append((full_prefix + spec.name, spec))
    return out


def unknown_keys(params: Mapping[str, Any],
                 extra_known: Iterable[str] = ()) -> list[tuple[str, str | None]]:
    """Keys of ``params`` that no spec (nor a node-only parameter, ``extra_known`` or rclpy)
    declares, each with the closest known name as a suggestion (None when nothing is
    close): typos such as ``allocation.objectiv`` or ``thrusters.surge_port.min_thurst``."""
    names = _thruster_names_of(params)
    known = [key for key, _ in all_specs(names) + node_only_specs(names)]
    known += list(extra_known) + list(ROS_OWN_PARAMS)
    known_set = set(known)
    out = []
    for key in params:
        if key in known_set or key.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        out.append((key, close[0] if close else None))
    return out


def _thruster_names_of(params: Mapping[str, Any]) -> list[str]:
    """``thruster_names`` when it is a list of names, else the names the keys use
    (``thrusters.<name>.``: a snippet of one thruster's fields has no thruster_names)."""
    names = params.get('thruster_names')
    if isinstance(names, (list, tuple)) and names and all(isinstance(n, str) for n in names):
        return list(names)
    return sorted({key.split('.')[1] for key in params
                   if key.startswith('thrusters.') and key.count('.') >= 2})


def unknown_key_message(key: str, suggestion: str | None) -> str:
    hint = f"; did you mean '{suggestion}'?" if suggestion else ''
    return f"unknown parameter '{key}'{hint}"


class UnknownParameterError(ConfigError):
    """Keys no node declares (a typo, in the tools' strict reading); ``param`` is the first,
    ``unknown`` every (key, closest known name)."""

    def __init__(self, unknown: list[tuple[str, str | None]]):
        ValueError.__init__(self, '; '.join(unknown_key_message(k, s) for k, s in unknown))
        self.param = unknown[0][0]
        self.problem = str(self)
        self.unknown = unknown


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested YAML mapping -> flat ``a.b.c`` parameter names, as ROS 2 does."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        full = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, full + '.'))
        else:
            flat[full] = value
    return flat


class _RosYamlLoader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):  # libyaml: 10 x faster
    """PyYAML's safe loader with the scalars read as ROS 2's parameter-file parser reads
    them: ``1e3`` is a float (YAML 1.1 would make it a string)."""


_RosYamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'), list('-+0123456789.'))


def _file_value_problem(value: Any) -> str | None:
    """What ROS 2's parameter-file parser refuses in a value that PyYAML reads: no value,
    a list mixing types (``[0, 0.5]``), a nested list."""
    if value is None:
        return 'has no value'
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if any(v is None or isinstance(v, (list, Mapping)) for v in value):
            return f'must be a flat list of values, got {value!r}'
        if len(kinds) > 1:
            hint = ' (write every number with a decimal point)' if kinds <= {int, float} else ''
            return f'mixes types in one list{hint}: {value!r}'
    return None


def read_params_file(path: str, node_name: str = 'allocator_node',
                     strict: bool = True) -> dict[str, Any]:
    """Flat parameters of ``node_name`` from a ROS 2 params file (``/**`` then the node's own).

    ``strict`` (the tools): a key no node declares is an error (UnknownParameterError, with
    the closest known name), in every node's section, and so is a value ROS 2's parser or a
    node-only parameter's own node would refuse, so that a file the tools accept starts every
    node. The nodes themselves read parameters through rclpy and warn on unknown keys."""
    with open(path, encoding='utf-8') as f:
        try:
            doc = yaml.load(f, Loader=_RosYamlLoader)
        except yaml.YAMLError as err:
            raise ConfigError(path, f'is not valid YAML: {err}') from None
    if not isinstance(doc, Mapping):
        raise ConfigError(path, 'must be a mapping of node names to ros__parameters')
    sections: dict[str, dict[str, Any]] = {}
    for section, block in doc.items():
        values = block.get('ros__parameters') if isinstance(block, Mapping) else None
        if not isinstance(values, Mapping):
            if section in ('/**', node_name, '/' + node_name) or strict:
                raise ConfigError(f'{path}: {section}', "needs a 'ros__parameters' mapping")
            continue
        sections[str(section)] = flatten(values)
    params: dict[str, Any] = {}
    for section in ('/**', node_name, '/' + node_name):
        params.update(sections.get(section, {}))
    if not params:
        raise ConfigError(path, f"has no '/**' or '{node_name}' ros__parameters section")
    if strict:
        for section, block in sections.items():
            _check_strictly({**sections.get('/**', {}), **block} if section != '/**'
                            else block)
    return params


def _check_strictly(params: Mapping[str, Any]) -> None:
    for key, value in params.items():
        problem = _file_value_problem(value)
        if problem:
            raise ConfigError(key, problem)
    unknown = unknown_keys(params)
    if unknown:
        raise UnknownParameterError(unknown)
    for key, spec in node_only_specs(_thruster_names_of(params)):
        if key in params:
            _check(key, spec, params[key])


def load_config(path: str, node_name: str = 'allocator_node',
                strict: bool = True) -> SystemConfig:
    """The validated config of ``node_name`` from a params file (``strict``: see
    read_params_file)."""
    return SystemConfig.from_parameters(read_params_file(path, node_name, strict))


def replace_thruster(cfg: SystemConfig, name: str, **changes: Any) -> SystemConfig:
    """Convenience for tools and tests: a config with one thruster's fields changed."""
    return cfg.with_values({thruster_param(name, k): v for k, v in changes.items()})


__all__ = [
    'AXES', 'VOLTAGE_LIMIT', 'ConfigError', 'ParamSpec', 'GLOBAL_PARAMS', 'THRUSTER_PARAMS',
    'DETECTOR_PARAMS', 'DetectorConfig', 'BATTERY_PARAMS', 'BatteryConfig',
    'ESC_PARAMS', 'EscConfig', 'esc_parameters',
    'esc_line_fields',
    'PLANT_PARAMS', 'PLANT_PREFIX', 'PlantConfig', 'ESC_PLANT_PARAMS', 'EscPlantConfig',
    'ThrusterConfig', 'SystemConfig',
    'all_specs', 'flatten', 'read_params_file', 'load_config', 'thruster_param',
    'replace_thruster', 'unknown_keys', 'unknown_key_message', 'ROS_OWN_PARAMS',
    'FAULT_KINDS', 'NODE_ONLY_PARAMS', 'node_only_specs', 'UnknownParameterError',
]
