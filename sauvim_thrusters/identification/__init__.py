"""Thruster identification and amplifier tuning: rig data and Blue Robotics bench
tables, the paper's line fits (Fig. 5-6), the ESC model fit, their reports and the
simulated bench. Pure Python, no rclpy.
"""
