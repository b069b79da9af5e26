"""The ArduSub bridge's MAVLink side (settings, override packing, interlock, output functions,
telemetry, the link): pure Python + pymavlink, no rclpy; nodes/ardusub_bridge.py is its node."""
