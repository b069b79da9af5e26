"""Estimation (paper Fig. 7, blue path): thrusts and the body wrench from measured
shaft speeds, and fault detection against each thruster's expected response.
Pure Python, no rclpy.
"""
