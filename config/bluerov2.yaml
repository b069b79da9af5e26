# BlueROV2-like vehicle: 6 T200-class thrusters, five axes controlled (pitch left out).
# Layout (frame base_link FLU: x forward, y left, z up; metres from the centre of mass):
#   4 horizontal vectored thrusters as on the Heavy (see bluerov2_heavy.yaml): surge, sway,
#     yaw, 0.085 m below the centre of mass so surge couples into pitch and sway into roll;
#   2 vertical thrusters abeam the centre of mass (x 0, y +-0.111): heave and roll.
# No thruster makes a pitch moment of its own: the only pitch moment is the -0.085 m x surge
# force coupling, so the TCM over all six axes has rank 5 and config validation rejects it
# ("uncontrollable direction(s): 0.09 surge +1.00 pitch"). Dropping surge would also leave a
# full-rank TCM, but pitch is the axis to drop: the vehicle is passively stable in pitch
# (centre of buoyancy above the centre of mass) and surge is what it is for. The allocator
# then controls surge, sway, heave, roll and yaw exactly (1-dimensional nullspace); the pitch
# moment that comes with surge thrust shows in the achieved and the estimated wrench.
#
# Thrusters, amplifiers and the simulated plant are the T200-like ones of bluerov2_heavy.yaml
# (forward_slope = r G = 6.0 N/V, reverse_slope = 4.8 N/V, dead zone = 0.8 A / 2.0 A/V = 0.4 V,
# time_constant 0.0227 s, estimator.speed_noise 6 rad/s for the coarse commutation sensor).
/**:
  ros__parameters:
    frame_id: base_link
    center_of_mass: [0.0, 0.0, 0.0]
    controlled_axes: [surge, sway, heave, roll, yaw]
    command_timeout: 0.5
    command_max_age: 0.5
    thruster_names: [front_port, front_stbd, rear_port, rear_stbd, vertical_port, vertical_stbd]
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
      vertical_port:
        position: [0.0, 0.111, 0.0]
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
      vertical_stbd:
        position: [0.0, -0.111, 0.0]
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
