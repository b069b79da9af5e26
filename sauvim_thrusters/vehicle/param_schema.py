"""The parameter schema: every parameter's name, type, default, units and range.

The tables live here once: the nodes declare ROS parameters from them (with descriptors),
the tools read the same names from a ROS 2 parameter YAML file, scripts/param_table.py
prints them for docs/parameters.md. Per-thruster values are flattened as
``thrusters.<name>.<field>``; the simulated plant of a thruster (only the driver needs it)
sits under ``thrusters.<name>.sim.<field>``.

No rclpy import: pure Python.
"""

from __future__ import annotations

from typing import Iterable

from ..models import VOLTAGE_LIMIT
from .geometry import AXES
from .param_spec import ParamSpec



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

# Where the thruster geometry comes from (description.py, docs/robot_description.md).
GEOMETRY_PARAMS: tuple[ParamSpec, ...] = (
    _spec('geometry.source', 'string', 'parameters', '',
          "Where thruster positions and directions come from: 'parameters' "
          '(thrusters.<name>.position / .direction) or \'robot_description\': the URDF of the '
          'robot_description topic (transient local, as robot_state_publisher publishes it), '
          'else the robot_description parameter, else geometry.urdf_file; each thruster is '
          'the joint thrusters.<name>.joint, its direction the joint axis in frame_id.',
          choices=('parameters', 'robot_description'), read_only=True),
    _spec('geometry.urdf_file', 'string', '', '',
          'With geometry.source robot_description: a .urdf file, or a .xacro expanded with '
          'geometry.xacro_args, used until a description arrives on the topic.',
          read_only=True),
    _spec('geometry.xacro_args', 'string', '', '',
          'xacro arguments of geometry.urdf_file: NAME:=VALUE pairs separated by spaces, as '
          'on the xacro command line.', read_only=True),
    _spec('geometry.package_paths', 'string', '', '',
          "Share folders of description packages for xacro's $(find PKG): PKG:=PATH pairs "
          'separated by spaces (a venv has no ament index for them); other packages are '
          'looked up in the ament index.', read_only=True),
    _spec('geometry.center_of_mass_from_description', 'bool', False, '',
          "With geometry.source robot_description: take center_of_mass from the frame_id "
          "link's <inertial> origin instead of the center_of_mass parameter (a "
          'center_of_mass change is then refused).'),
    _spec('robot_description', 'string', '', '',
          'With geometry.source robot_description: the URDF text, used until a description '
          'arrives on the robot_description topic (before geometry.urdf_file).'),
)
GLOBAL_PARAMS += GEOMETRY_PARAMS

THRUSTER_PARAMS: tuple[ParamSpec, ...] = (
    _spec('model', 'string', 'lines', '',
          "Thruster model: 'lines', the paper's current-mode amplifier (thrust in two lines past "
          "a dead zone, the slope and dead-zone fields), or 'esc', an open-loop ESC thruster "
          '(T200 class) identified from bench tables (supply_voltage, pwm.*, esc.*). For an '
          'ESC thruster the line fields are optional: left out, they are derived from its '
          'curve at supply_voltage (full-throttle thrusts, least-squares lines and k).',
          choices=('lines', 'esc'), read_only=True),
    _spec('position', 'double_array', None, 'm',
          'Thruster position in the vehicle frame (with geometry.source robot_description: '
          'from the description, not required).', length=3),
    _spec('direction', 'double_array', None, '',
          'Unit vector of positive (forward) thrust in the vehicle frame (with '
          'geometry.source robot_description: from the description, not required).',
          length=3),
    _spec('joint', 'string', '', '',
          'With geometry.source robot_description: the joint of this thruster in the '
          'description (empty: the joint named as the thruster).', read_only=True),
    _spec('thrust_sign', 'integer', 1, '',
          'With geometry.source robot_description: +1, positive thrust along the joint axis, '
          'or -1, against it (a reversed propeller).', min=-1, max=1),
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
          'allocator_node and estimator_node: a battery_state reading older than this is '
          'stale and the nominal supply_voltage is used until a fresh one arrives (counted on '
          '/diagnostics).',
          min=0.01, max=600.0),
    _spec('supply.min_voltage', 'double', 0.0, 'V',
          'allocator_node and estimator_node: battery_state voltages below this are rejected '
          'as implausible; 0: the lowest supply the ESC models cover (their measured range '
          'less 1 V).',
          min=0.0, max=1000.0),
    _spec('supply.max_voltage', 'double', 0.0, 'V',
          'allocator_node and estimator_node: battery_state voltages above this are rejected '
          'as implausible; 0: the highest supply the ESC models cover (their measured range '
          'plus 1 V).',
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

# The ArduSub bridge (ardusub_bridge, sauvim_thrusters/ardusub, docs/ardusub.md): its own
# parameters, (prefix, spec); only that node declares them.
ARDUSUB_PARAMS: tuple[tuple[str, ParamSpec], ...] = (
    ('thrusters.<name>.', _spec(
        'channel', 'integer', 0, '',
        'ardusub_bridge: the autopilot servo output (SERVOn, 1..16) that drives this thruster '
        'through RC passthrough (RCINn); 0: not driven by the bridge. Two thrusters on one '
        'output are a configuration error.', min=0, max=16, read_only=True)),
    ('ardusub.', _spec(
        'url', 'string', 'udpin:0.0.0.0:14550', '',
        'pymavlink connection string of the autopilot: udpin:HOST:PORT (BlueOS sends to the '
        'topside on 14550), udpout:HOST:PORT, tcp:HOST:PORT or a serial device (with '
        'ardusub.baud).', read_only=True)),
    ('ardusub.', _spec('baud', 'integer', 115200, 'baud',
                       'Baud rate of a serial ardusub.url.', min=1200, max=12000000,
                       read_only=True)),
    ('ardusub.', _spec('system_id', 'integer', 255, '',
                       "The bridge's MAVLink system id: the vehicle's SYSID_MYGCS (255), the "
                       'only system whose RC overrides ArduSub takes.', min=1, max=255,
                       read_only=True)),
    ('ardusub.', _spec('component_id', 'integer', 190, '',
                       "The bridge's MAVLink component id (190: MAV_COMP_ID_MISSIONPLANNER, a "
                       'ground station).', min=1, max=255, read_only=True)),
    ('ardusub.', _spec('target_system', 'integer', 1, '',
                       "The vehicle's system id (its SYSID_THISMAV); messages from any other "
                       'system are ignored and counted.', min=1, max=255, read_only=True)),
    ('ardusub.', _spec('rate', 'double', 50.0, 'Hz',
                       'Rate of RC_CHANNELS_OVERRIDE (ArduSub copies overrides at 50 Hz: no '
                       'gain above it); a new cmd_pwm is sent at once.', min=1.0, max=100.0,
                       read_only=True)),
    ('ardusub.', _spec('require_armed', 'bool', True, '',
                       'Safety interlock: only neutral pulses while the vehicle reports '
                       'disarmed, and after it re-arms until a command newer than the arming '
                       'arrives (passthrough outputs spin the thrusters even disarmed).',
                       read_only=True)),
    ('ardusub.', _spec('configure_outputs', 'bool', True, '',
                       'Set each mapped output\'s SERVOn_FUNCTION to RCIN passthrough of its '
                       'channel at start (confirmed) and restore the saved functions on stop; '
                       'false: leave the functions as the user set them.', read_only=True)),
    ('ardusub.', _spec('signing_key_file', 'string', '', '',
                       'MAVLink 2 signing: a file with the 32-byte secret key as 64 hex digits, '
                       'or a passphrase (its SHA-256 is the key, as MAVProxy and QGroundControl '
                       'derive it). The bridge then signs what it sends and accepts only signed '
                       'messages. Empty: no signing.', read_only=True)),
    ('ardusub.', _spec('link_timeout', 'double', 2.0, 's',
                       'No vehicle heartbeat for this long is a link loss: neutral, then '
                       'overrides resume (and the outputs are checked) when it is back.',
                       min=0.2, max=60.0, read_only=True)),
    ('ardusub.', _spec('param_timeout', 'double', 0.3, 's',
                       'Wait for a PARAM_VALUE before a PARAM_SET or PARAM_REQUEST_READ is sent '
                       'again.', min=0.01, max=10.0, read_only=True)),
    ('ardusub.', _spec('stop_timeout', 'double', 3.0, 's',
                       'Longest the stop sequence (neutral, release, restore the functions) '
                       'waits for the vehicle before it gives up and writes the saved '
                       'functions to a file.', min=0.1, max=60.0, read_only=True)),
    ('ardusub.', _spec('telemetry_rate', 'double', 10.0, 'Hz',
                       'Rate asked of SERVO_OUTPUT_RAW, SYS_STATUS, BATTERY_STATUS and the '
                       'ESC_TELEMETRY messages (MAV_CMD_SET_MESSAGE_INTERVAL).', min=0.5,
                       max=100.0, read_only=True)),
    ('ardusub.', _spec('restore_dir', 'string', '', '',
                       'Folder of the saved-functions file written when they cannot be '
                       'restored; empty: $ROS_HOME/sauvim_thrusters (~/.ros/sauvim_thrusters).',
                       read_only=True)),
)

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
) + tuple(('ardusub_bridge', prefix, spec) for prefix, spec in ARDUSUB_PARAMS)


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


# Which nodes use a parameter: a mistyped key whose closest known name one of them uses
# stops that node (it would run on a default or without the block); the other nodes, which
# read the shared file too, warn and run.
NODE_NAMES = ('allocator_node', 'thruster_driver_node', 'estimator_node',
              'thruster_markers_node', 'ardusub_bridge')
PLANT_USERS = ('thruster_driver_node',)  # the thrusters.<name>.sim.* blocks
_USERS_BY_PREFIX: tuple[tuple[str, tuple[str, ...]], ...] = (
    ('allocation.use_availability', ('allocator_node', 'thruster_markers_node')),
    ('allocation.', ('allocator_node',)),
    ('command_timeout', ('allocator_node', 'thruster_driver_node', 'ardusub_bridge')),
    ('command_max_age', ('allocator_node', 'thruster_driver_node', 'ardusub_bridge')),
    ('supply.', ('allocator_node', 'estimator_node')),
    ('estimator.', ('estimator_node',)),
    ('battery.', ('thruster_driver_node',)),
) + tuple((spec.name, ('thruster_driver_node',)) for spec in GLOBAL_PARAMS
          if spec.description.startswith('thruster_driver_node:'))


def nodes_using(full_name: str) -> tuple[str, ...]:
    """The nodes that use the parameter ``full_name`` (a schema or node-only name)."""
    parts = full_name.split('.')
    if parts[0] == 'thrusters' and len(parts) > 3 and parts[2] == PLANT_PREFIX.rstrip('.'):
        return PLANT_USERS
    for node, prefix, spec in NODE_ONLY_PARAMS:
        head, _, tail = (prefix + spec.name).partition('<name>')
        if (full_name == head if not _ else
                full_name.startswith(head) and full_name.endswith(tail)
                and '.' not in full_name[len(head):len(full_name) - len(tail)]):
            return (node,)
    for prefix, users in _USERS_BY_PREFIX:
        if full_name == prefix or (prefix.endswith('.') and full_name.startswith(prefix)):
            return users
    return NODE_NAMES
