"""The ROS layer: the nodes' base class, parameters declared from the schema,
diagnostics, message helpers, the CDR wire codec, QoS, the Fast DDS profile, the
start-up and stop sequence, stop signals and the executables' entry points.
"""
