# BlueROV2 Heavy-like vehicle: 8 T200-class thrusters, all six axes controlled.
# Layout (frame base_link FLU: x forward, y left, z up; metres from the centre of mass):
#   4 horizontal thrusters at the corners (x +-0.156, y +-0.111), 0.085 m below the centre of
#     mass, thrust axes at 45 degrees to x ("vectored"): they give surge, sway and yaw, and,
#     being low, surge couples into pitch and sway into roll;
#   4 vertical thrusters further out (x +-0.12, y +-0.218) give heave, roll and pitch.
# TCM rank 6 with a 2-dimensional nullspace. Positions after the BlueROV2 Heavy drawings as
# used in von Benzon et al., "An open-source benchmark simulator: control of a BlueROV2
# underwater robot" (JMSE 2022); a documented assumption, not a measured vehicle.
#
# Thruster: T200-like at 16 V (datasheet about 5.2 kgf = 51 N forward, 4.1 kgf = 40 N
# reverse), derated to 50 N forward and 39 N reverse (378 rad/s, 3600 rpm, at full forward
# thrust), kept in the project's model: current-mode amplifier with a +/-10 V input, a pair
# of linear thrust-voltage lines and T = k w|w|.
# The simulated plant (sim.*) and the model fields agree as calibrating the plant would give:
#   r_fwd = k_t K / k_q = 0.00035 * 0.025 / 2.9167e-6 = 3.0 N/A -> forward_slope = r G = 6.0 N/V
#   r_rev = 0.000275 * 0.025 / 2.8646e-6 = 2.4 N/A              -> reverse_slope = 4.8 N/V
#   dead zone = friction_current / amplifier_gain = 0.8 / 2.0 = 0.4 V
# so 50 N forward needs 0.4 + 50 / 6 = 8.73 V and 17.5 A, inside the 20 A current limit.
# The brushless motor has no gearbox (gear_ratio 1); its 42 commutation edges per
# revolution (7 pole pairs x 6) stand in for the Hall sensor: one edge in the 0.05 s window
# is 3.0 rad/s, hence estimator.speed_noise 6 rad/s. time_constant = J / (2 k_q w_max)
# = 5e-5 / (2 x 2.9167e-6 x 378) = 0.0227 s.
/**:
  ros__parameters:
    frame_id: base_link
    center_of_mass: [0.0, 0.0, 0.0]
    controlled_axes: [surge, sway, heave, roll, pitch, yaw]
    command_timeout: 0.5
    command_max_age: 0.5
    thruster_names: [front_port, front_stbd, rear_port, rear_stbd,
                     vertical_front_port, vertical_front_stbd, vertical_rear_port,
                     vertical_rear_stbd]
    allocation:
      objective: min_thrust
      axis_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      deadzone_avoidance: false
    publish_rate: 100.0
    simulation_rate: 1000.0
    speed_window: 0.05
    seed: 0
    watchdog_ramp_rate: 20.0
    watchdog_brake: true
    estimator:
      stale_timeout: 0.2
      # one Hall edge is 3.0 rad/s here (42 edges per revolution, 0.05 s window)
      speed_noise: 6.0
    thrusters:
      front_port:
        position: [0.156, 0.111, -0.085]
        direction: [0.7071067811865476, -0.7071067811865476, 0.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      front_stbd:
        position: [0.156, -0.111, -0.085]
        direction: [0.7071067811865476, 0.7071067811865476, 0.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      rear_port:
        position: [-0.156, 0.111, -0.085]
        direction: [0.7071067811865476, 0.7071067811865476, 0.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      rear_stbd:
        position: [-0.156, -0.111, -0.085]
        direction: [0.7071067811865476, -0.7071067811865476, 0.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      vertical_front_port:
        position: [0.12, 0.218, 0.0]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      vertical_front_stbd:
        position: [0.12, -0.218, 0.0]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      vertical_rear_port:
        position: [-0.12, 0.218, 0.0]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
      vertical_rear_stbd:
        position: [-0.12, -0.218, 0.0]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 50.0
        max_reverse_thrust: 39.0
        forward_slope: 6.0
        reverse_slope: 4.8
        forward_deadzone: 0.4
        reverse_deadzone: 0.4
        voltage_offset: 0.0
        forward_thrust_coeff: 0.00035
        reverse_thrust_coeff: 0.000275
        min_thrust: 1.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.02268
        sim:
          amplifier_gain: 2.0
          offset_bias: 0.0
          current_limit: 20.0
          friction_current: 0.8
          torque_constant: 0.025
          forward_torque_coeff: 2.916666666666667e-06
          reverse_torque_coeff: 2.864583333333334e-06
          forward_thrust_coeff: 0.00035
          reverse_thrust_coeff: 0.000275
          rotor_inertia: 0.00005
          hall_pulses_per_rev: 42
          gear_ratio: 1.0
