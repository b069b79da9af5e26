"""Command-line tools on the configuration and the calibration: ``fit_thruster``,
``virtual_rig`` and ``thruster_curve``. They need no ROS.
"""
