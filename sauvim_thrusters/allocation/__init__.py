"""Thrust allocation (paper Fig. 7, red path): the exact bounded allocator, the
pseudo-inverse baselines it is compared with, and supply compensation for ESC
thrusters. Pure Python, no rclpy.
"""
