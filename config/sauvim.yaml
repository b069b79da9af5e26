# SAUVIM: 8 redundant thrusters (2 large longitudinal, 2 lateral, 4 vertical).
# The paper's numeric TCM (Eq. 10) is lost in our copy; this geometry is a documented
# SAUVIM-like assumption: vehicle about 6 x 2 x 2 m, frame base_link FLU (x forward, y left,
# z up), horizontal thrusters below the centre of mass so surge couples into pitch and sway
# into roll, TCM of rank 6 with a 2-dimensional nullspace.
#
# Model fields (forward_slope ... reverse_thrust_coeff) are what calibrating the simulated
# amplifiers (sim.*) with fit_thruster gives: slope = r G, dead zone = i_f / G with
# r = k_t K / k_q, so the closed loop reproduces the command; the maximum thrusts are the
# tuned amplifiers' full thrust at +/-10 V, r (I_limit - i_f). The large thruster is the one
# of shared/rig-data/large_thruster_rig (tuned run), the small one small_thruster_rig.
# time_constant = J / (2 k_q w_max) of the simulated rotor (w_max: speed at max_forward_thrust).
/**:
  ros__parameters:
    frame_id: base_link
    center_of_mass: [0.05, 0.0, 0.1]
    controlled_axes: [surge, sway, heave, roll, pitch, yaw]
    command_timeout: 0.5
    command_max_age: 0.5
    thruster_names: [surge_port, surge_stbd, sway_bow, sway_stern, heave_bow_port, heave_bow_stbd, heave_stern_port, heave_stern_stbd]
    allocation:
      objective: min_thrust
      axis_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      deadzone_avoidance: false
      use_availability: true
    publish_rate: 100.0
    simulation_rate: 1000.0
    speed_window: 0.05
    seed: 0
    watchdog_ramp_rate: 20.0
    watchdog_brake: true
    estimator:
      stale_timeout: 0.2
      # fault detection (fault_detection.FaultDetector)
      detection_time: 0.1
      command_lag: 0.25
      recovery_time: 2.0
      speed_tolerance: 0.1
      speed_noise: 2.0
      timing_tolerance: 0.03
      frozen_time: 0.2
      efficiency_window: 1.0
      degraded_efficiency: 0.8
      recovered_efficiency: 0.9
      failed_efficiency: 0.2
    thrusters:
      surge_port:
        position: [-2.55, 0.7, -0.4]
        direction: [1.0, 0.0, 0.0]
        max_forward_thrust: 249.66
        max_reverse_thrust: 110.01
        forward_slope: 26.28
        reverse_slope: 11.58
        forward_deadzone: 0.5
        reverse_deadzone: 0.5
        voltage_offset: 0.0
        forward_thrust_coeff: 0.025
        reverse_thrust_coeff: 0.011
        min_thrust: 15.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.1096
        sim:
          amplifier_gain: 1.2
          offset_bias: 0.0
          current_limit: 12.0
          friction_current: 0.6
          torque_constant: 1.0
          forward_torque_coeff: 0.0011415525114155253
          reverse_torque_coeff: 0.0011398963730569946
          forward_thrust_coeff: 0.025
          reverse_thrust_coeff: 0.011
          rotor_inertia: 0.025
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      surge_stbd:
        position: [-2.55, -0.7, -0.4]
        direction: [1.0, 0.0, 0.0]
        max_forward_thrust: 249.66
        max_reverse_thrust: 110.01
        forward_slope: 26.28
        reverse_slope: 11.58
        forward_deadzone: 0.5
        reverse_deadzone: 0.5
        voltage_offset: 0.0
        forward_thrust_coeff: 0.025
        reverse_thrust_coeff: 0.011
        min_thrust: 15.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.1096
        sim:
          amplifier_gain: 1.2
          offset_bias: 0.0
          current_limit: 12.0
          friction_current: 0.6
          torque_constant: 1.0
          forward_torque_coeff: 0.0011415525114155253
          reverse_torque_coeff: 0.0011398963730569946
          forward_thrust_coeff: 0.025
          reverse_thrust_coeff: 0.011
          rotor_inertia: 0.025
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      sway_bow:
        position: [2.05, 0.0, -0.35]
        direction: [0.0, 1.0, 0.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      sway_stern:
        position: [-1.85, 0.0, -0.35]
        direction: [0.0, 1.0, 0.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      heave_bow_port:
        position: [1.75, 0.65, 0.05]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      heave_bow_stbd:
        position: [1.75, -0.65, 0.05]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      heave_stern_port:
        position: [-1.6, 0.65, 0.05]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
      heave_stern_stbd:
        position: [-1.6, -0.65, 0.05]
        direction: [0.0, 0.0, 1.0]
        max_forward_thrust: 109.5
        max_reverse_thrust: 39.75
        forward_slope: 11.68
        reverse_slope: 4.24
        forward_deadzone: 0.625
        reverse_deadzone: 0.625
        voltage_offset: 0.0
        forward_thrust_coeff: 0.011
        reverse_thrust_coeff: 0.004
        min_thrust: 8.0
        weight: 1.0
        capacity: 1.0
        time_constant: 0.0798
        sim:
          amplifier_gain: 0.8
          offset_bias: 0.0
          current_limit: 8.0
          friction_current: 0.5
          torque_constant: 1.0
          forward_torque_coeff: 0.0007534246575342466
          reverse_torque_coeff: 0.0007547169811320755
          forward_thrust_coeff: 0.011
          reverse_thrust_coeff: 0.004
          rotor_inertia: 0.012
          hall_pulses_per_rev: 24
          gear_ratio: 20.0
