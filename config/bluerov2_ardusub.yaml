# BlueROV2 on ArduSub (frame vectored, FRAME_CONFIG 1), driven through ardusub_bridge:
# config/bluerov2.yaml's vehicle (geometry, the fitted T200 ESC model, five controlled axes)
# with each thruster on the autopilot output of its ArduSub motor number, and no simulated
# plant (the thrusters are real). docs/ardusub.md says how to run it.
#
# ArduSub's motor numbers and directions (AP_Motors6DOF, SUB_FRAME_VECTORED; body frame FRD
# there, FLU here): motor n's positive output (pulse above 1500) pushes the vehicle along
#   1 front starboard  back and to starboard      5 vertical starboard  down
#   2 front port       back and to port           6 vertical port       down
#   3 rear starboard   forward and to starboard
#   4 rear port        forward and to port
# Each thruster's `direction` below is the vehicle's own (as in bluerov2.yaml); where it is
# opposite to ArduSub's motor direction, pwm.forward is below pwm.neutral (1100 us): on
# passthrough outputs ArduSub's mixer and its MOTn_DIRECTION are bypassed, so the bridge
# sends exactly what the motor needs. This assumes MOTn_DIRECTION = 1 (normal) on every
# motor: for a motor your vehicle has at -1 (reversed), swap its pwm.forward and pwm.reverse.
#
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
    controlled_axes: [surge, sway, heave, roll, yaw]
    command_timeout: 0.5
    command_max_age: 0.5
    thruster_names: [front_port, front_stbd, rear_port, rear_stbd, vertical_port, vertical_stbd]
    allocation:
      objective: min_thrust
      axis_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      deadzone_avoidance: false
    # ESC telemetry rpm (ESC_TELEMETRY_*) is the ESC's latest reading, not a Hall count over
    # 50 ms: the estimator's detector averages its expected speed over a short window.
    speed_window: 0.01
    estimator:
      stale_timeout: 0.2
      # the ESC telemetry's eRPM quantum is 1.5 rad/s (100 eRPM, 7 pole pairs)
      speed_noise: 6.0
    # ardusub_bridge (docs/ardusub.md)
    ardusub:
      url: udpin:0.0.0.0:14550  # BlueOS's default MAVLink endpoint to the topside
      system_id: 255  # the vehicle's SYSID_MYGCS
      target_system: 1  # the vehicle's SYSID_THISMAV
      rate: 50.0
      require_armed: true
      configure_outputs: true
      signing_key_file: ''
    thrusters:
      front_port:
        position: [0.156, 0.111, -0.085]
        direction: [0.7071067811865476, -0.7071067811865476, 0.0]
        channel: 2  # ArduSub motor 2, reversed
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1100.0
          reverse: 1900.0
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
      front_stbd:
        position: [0.156, -0.111, -0.085]
        direction: [0.7071067811865476, 0.7071067811865476, 0.0]
        channel: 1  # ArduSub motor 1, reversed
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1100.0
          reverse: 1900.0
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
      rear_port:
        position: [-0.156, 0.111, -0.085]
        direction: [0.7071067811865476, 0.7071067811865476, 0.0]
        channel: 4  # ArduSub motor 4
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
      rear_stbd:
        position: [-0.156, -0.111, -0.085]
        direction: [0.7071067811865476, -0.7071067811865476, 0.0]
        channel: 3  # ArduSub motor 3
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
      vertical_port:
        position: [0.0, 0.111, 0.0]
        direction: [0.0, 0.0, 1.0]
        channel: 6  # ArduSub motor 6, reversed
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1100.0
          reverse: 1900.0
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
      vertical_stbd:
        position: [0.0, -0.111, 0.0]
        direction: [0.0, 0.0, 1.0]
        channel: 5  # ArduSub motor 5, reversed
        model: esc
        supply_voltage: 16.0
        pwm:
          neutral: 1500.0
          forward: 1100.0
          reverse: 1900.0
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
