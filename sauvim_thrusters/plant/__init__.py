"""The simulated plant the driver runs: current-mode amplifiers and rotors with a Hall
sensor (the paper's), open-loop ESCs with brushless motors, and the battery that
supplies them. Pure Python and numpy, no rclpy.
"""
