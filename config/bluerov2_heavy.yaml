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
# Thruster: Blue Robotics T200 on an open-loop ESC (datasheet at 16 V about 5.2 kgf = 51 N
# forward, 4.1 kgf = 40 N reverse; the fitted model gives 52.0 / 40.1 N at full throttle).
# The brushless motor has no gearbox (gear_ratio 1); its 42 commutation edges per
# revolution (7 pole pairs x 6) stand in for the Hall sensor: one edge in the 0.05 s window
# is 3.0 rad/s, hence estimator.speed_noise 6 rad/s. time_constant = J / (2 k_q w_max)
# = 5e-5 / (2 x 2.9167e-6 x 378) = 0.0227 s.
# Thruster model (allocator and estimator): model esc, the ESC model fitted on the Blue
# Robotics T200 bench tables (shared/thruster-data, 10-20 V; docs/esc_thrusters.md) at a
# nominal supply_voltage of 16 V (a charged 4S pack under load), identical for every
# thruster; the line fields are derived from it (max thrusts: full throttle at 16 V).
# Reproduce the thrusters' model blocks with
#   fit_thruster ../shared/thruster-data/T200_10V.csv ../shared/thruster-data/T200_12V.csv \
#       ../shared/thruster-data/T200_16V.csv ../shared/thruster-data/T200_20V.csv \
#       --thruster t200 --supply-voltage 16 --yaml t200.yaml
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1900.0
          reverse: 1100.0
        esc:
          supply_voltages: [10.0, 12.0, 16.0, 20.0]
          input_knots: [-10.0, -9.0, -8.0, -7.0, -6.0, -5.0, -4.0,
                        -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0,
                        4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
          speed_table: [-279.0315, -263.2351, -241.4796, -219.2675, -195.1474, -169.1287, -141.0732,
                        -109.7138, -73.374, 0.0, 0.0, 0.0, 72.7551, 108.4017,
                        139.293, 167.1327, 191.9597, 217.3029, 240.1475, 261.7303, 279.3927,
                        -311.6158, -292.4069, -269.7057, -244.528, -218.0077, -190.08, -160.1123,
                        -126.7664, -85.9152, -36.2131, 0.0, 35.8131, 85.0115, 124.2081,
                        158.6085, 188.128, 216.7846, 244.0326, 270.6608, 294.0122, 313.5892,
                        -362.9965, -343.7164, -314.5069, -286.552, -255.534, -224.116, -189.2694,
                        -151.6813, -106.4455, -47.0715, 0.0, 46.1605, 105.4926, 151.163,
                        188.7385, 222.9169, 256.1424, 286.4588, 318.5428, 346.3962, 370.0215,
                        -396.1033, -373.2893, -340.2973, -302.7322, -270.0618, -233.4025, -194.0164,
                        -156.3717, -117.2704, -57.3205, 0.0, 55.6816, 114.3163, 150.9137,
                        188.1856, 228.9656, 267.2438, 302.306, 346.0339, 383.2513, 411.6511]
          forward_thrust_curve: [0.00032793458462855325, 1.4041946749398835e-07]
          reverse_thrust_curve: [0.00024431128328486213, 1.6617189699282522e-07]
        max_forward_thrust: 52.0  # full throttle at 16 V
        max_reverse_thrust: 40.1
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
