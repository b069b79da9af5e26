"""The vehicle and its configuration: thruster geometry (the TCM, paper Eq. 4-9), the
parameter schema, the typed and validated ``SystemConfig`` and ROS 2 params files.
Pure Python, no rclpy.
"""
