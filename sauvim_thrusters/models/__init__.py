"""Thruster models: thrust <-> input and shaft speed per thruster.

The paper's lines (amplifier input -> current -> thrust, thrust linear in shaft speed
squared; ``thruster_model``), the ESC thruster model of T200/T500-class thrusters
(``esc_model``) and the expected rotor response used by the fault detector
(``response_model``). Pure Python and numpy, no rclpy.
"""

VOLTAGE_LIMIT = 10.0  # amplifier input range, V (paper: "bound by +/-10 V")
