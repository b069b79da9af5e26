#!/usr/bin/env python3
"""The floor of the speed benchmark: each node's shape with none of its work.

The same topics, types, QoS, timers and Fast DDS profile as the node of that ``--shape``,
on rclpy's EventsExecutor with raw subscriptions, but no arithmetic: every output is a
message serialised once at start-up with the input's stamp copied into it, published, as
the nodes publish, only while something subscribes to it. What such a
process costs per message under the benchmark's load is what rclpy and Fast DDS cost on
this machine before any of the package's code runs; bench_pipeline.py runs it beside the
nodes in the same run and prints each node's CPU above it.

- ``allocator``: ``cmd_wrench`` -> the five allocation outputs (and ``thrusters/cmd_pwm``
  with ESC thrusters, which also subscribe ``battery_state``); ``thrusters/availability``
  subscribed; the 10 Hz watchdog and 1 Hz diagnostics timers, empty.
- ``driver``: ``thrusters/cmd_voltage`` subscribed; at ``publish_rate`` a timer publishes
  ``thrusters/shaft_speed`` stamped with the node clock; the 1 Hz diagnostics timer.
- ``estimator``: ``thrusters/shaft_speed`` -> ``estimated_wrench`` and
  ``thrusters/estimated_thrust`` with its stamp; the 1 Hz availability and diagnostics
  timers.

    python benchmarks/floor_nodes.py --shape driver --ros-args --params-file config/sauvim.yaml
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sauvim_thrusters.ros.fastdds import use_fastdds_profile  # noqa: E402

SHAPES = ('allocator', 'driver', 'estimator')
_STAMP = slice(4, 12)  # header.stamp in the CDR of a stamped message (after the encapsulation)
WATCHDOG_PERIOD = 0.1  # s, as allocator_node's
ONCE_A_SECOND = 1.0  # s: diagnostics, availability


def _own_arguments(argv: list[str]) -> tuple[list[str], str, float | None]:
    """(this script's arguments, the params file, a ``-p publish_rate:=`` override)."""
    ros = argv[argv.index('--ros-args') + 1:] if '--ros-args' in argv else []
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    path = str(Path(__file__).resolve().parents[1] / 'config' / 'sauvim.yaml')
    rate = None
    for flag, value in zip(ros, ros[1:]):
        if flag == '--params-file':
            path = value
        elif flag == '-p' and value.startswith('publish_rate:='):
            rate = float(value.split(':=', 1)[1])
    return own, path, rate


def main() -> int:
    own, path, rate = _own_arguments(sys.argv[1:])
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--shape', choices=SHAPES, required=True)
    args = parser.parse_args(own)
    use_fastdds_profile()
    import rclpy
    import rclpy.task
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import BatteryState, JointState
    from std_msgs.msg import Bool

    from sauvim_thrusters.vehicle.config import load_config
    from sauvim_thrusters.ros.qos import COMMAND_QOS, MEASUREMENT_QOS, STREAM_INPUT_QOS

    node_names = {'allocator': 'allocator_node', 'driver': 'thruster_driver_node',
                  'estimator': 'estimator_node'}
    cfg = load_config(path, node_names[args.shape])
    names = list(cfg.names)

    def joint_state(names, *fields):
        msg = JointState(name=names)
        msg.header.frame_id = cfg.frame_id
        for field in fields:
            setattr(msg, field, [0.0] * len(names))
        return bytearray(serialize_message(msg))

    rclpy.init(args=sys.argv)
    node = rclpy.create_node(f'floor_{args.shape}')
    outputs = []  # (publisher, template bytes)

    def output(msg_type, topic, template, qos):
        outputs.append((node.create_publisher(msg_type, topic, qos), template))

    def forward(data: bytes) -> None:  # each output with the input's stamp
        for pub, template in outputs:
            if pub.get_subscription_count():  # as the nodes skip the unread volatile topics
                template[_STAMP] = data[_STAMP]
                pub.publish(bytes(template))

    def ignore(*_):
        pass

    wrench_msg = WrenchStamped()
    wrench_msg.header.frame_id = cfg.frame_id
    wrench = bytearray(serialize_message(wrench_msg))
    if args.shape == 'allocator':
        esc = [t.name for t in cfg.thrusters if t.esc is not None]
        output(JointState, 'thrusters/cmd_voltage', joint_state(names, 'effort'), COMMAND_QOS)
        if esc:
            output(JointState, 'thrusters/cmd_pwm', joint_state(esc, 'effort'), COMMAND_QOS)
        output(JointState, 'thrusters/cmd_thrust', joint_state(names, 'effort'), COMMAND_QOS)
        output(WrenchStamped, 'allocation/achieved_wrench', wrench, COMMAND_QOS)
        output(WrenchStamped, 'allocation/shortfall', bytearray(wrench), COMMAND_QOS)
        saturated = node.create_publisher(Bool, 'allocation/saturated', COMMAND_QOS)
        saturated_bytes = serialize_message(Bool())

        def on_wrench(data: bytes) -> None:
            forward(data)
            if saturated.get_subscription_count():
                saturated.publish(saturated_bytes)
        node.create_subscription(WrenchStamped, 'cmd_wrench', on_wrench, STREAM_INPUT_QOS,
                                 raw=True)
        node.create_subscription(JointState, 'thrusters/availability', ignore,
                                 MEASUREMENT_QOS, raw=True)
        if esc:
            node.create_subscription(BatteryState, 'battery_state', ignore, MEASUREMENT_QOS,
                                     raw=True)
        node.create_timer(WATCHDOG_PERIOD, ignore)
    elif args.shape == 'driver':
        speed_pub = node.create_publisher(JointState, 'thrusters/shaft_speed', MEASUREMENT_QOS)
        speed = joint_state(names, 'velocity', 'effort')

        def on_tick() -> None:
            if speed_pub.get_subscription_count():
                sec, nanosec = divmod(node.get_clock().now().nanoseconds, 1_000_000_000)
                speed[_STAMP] = sec.to_bytes(4, 'little') + nanosec.to_bytes(4, 'little')
                speed_pub.publish(bytes(speed))
        node.create_subscription(JointState, 'thrusters/cmd_voltage', ignore, STREAM_INPUT_QOS,
                                 raw=True)
        node.create_timer(1.0 / (rate or cfg.publish_rate), on_tick)
    else:
        output(JointState, 'thrusters/estimated_thrust', joint_state(names, 'effort'),
               MEASUREMENT_QOS)
        output(WrenchStamped, 'estimated_wrench', wrench, MEASUREMENT_QOS)
        # cmd_voltage: the estimator drops it once the speeds carry the applied input
        node.create_subscription(JointState, 'thrusters/shaft_speed', forward,
                                 STREAM_INPUT_QOS, raw=True)
        node.create_timer(ONCE_A_SECOND, ignore)  # the availability heartbeat
    node.create_timer(ONCE_A_SECOND, ignore)  # diagnostics
    _spin_until_stopped(rclpy, node)
    return 0


def _spin_until_stopped(rclpy, node) -> None:
    """Spin ``node`` on an EventsExecutor, as the nodes do (in slices: node_runtime), until
    SIGINT or SIGTERM (rclpy's own handlers); then destroy it and shut down."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
    executor.add_node(node)
    never = rclpy.task.Future()
    try:
        while rclpy.ok():
            executor.spin_until_future_complete(never, timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # the stop asked for
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
