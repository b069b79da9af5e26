"""QoS: measured data reaches reliable and best-effort (sensor-data) subscribers alike;
commands are published reliable with a small depth; the stream subscriptions hold 50 ms at
2 kHz (their staleness bound is in time: test_command_queue.py)."""

import time

from geometry_msgs.msg import WrenchStamped
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from sensor_msgs.msg import JointState

from sauvim_thrusters.vehicle.param_schema import GLOBAL_PARAMS
from sauvim_thrusters.ros.qos import COMMAND_QOS, MEASUREMENT_QOS, STREAM_INPUT_QOS
from support import Pipeline, wait_until

MEASURED = {'thrusters/shaft_speed': JointState, 'thrusters/true_thrust': JointState,
            'thrusters/motor_current': JointState, 'thrusters/estimated_thrust': JointState,
            'estimated_wrench': WrenchStamped}
COMMANDS = {'cmd_wrench': 'allocator_node', 'thrusters/cmd_voltage': 'thruster_driver_node'}


def test_profiles():
    assert COMMAND_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert COMMAND_QOS.history == HistoryPolicy.KEEP_LAST and COMMAND_QOS.depth <= 10
    assert COMMAND_QOS.durability == DurabilityPolicy.VOLATILE  # no stale command replayed
    # the system default: reliable publishers serve both kinds of subscriber
    assert MEASUREMENT_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert MEASUREMENT_QOS.durability == DurabilityPolicy.VOLATILE
    assert STREAM_INPUT_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert STREAM_INPUT_QOS.durability == DurabilityPolicy.VOLATILE
    assert STREAM_INPUT_QOS.history == HistoryPolicy.KEEP_LAST
    assert STREAM_INPUT_QOS.depth >= 2000.0 * 0.05  # a 50 ms stall at 2 kHz
    # commands no older than the watchdogs trust, by default
    defaults = {spec.name: spec.default for spec in GLOBAL_PARAMS}
    assert defaults['command_max_age'] == defaults['command_timeout']


def test_best_effort_and_reliable_subscribers_receive_measured_data(ros, probe):
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    with Pipeline() as pipeline:
        for topic, msg_type in MEASURED.items():
            probe.subscribe(msg_type, topic, qos=qos_profile_sensor_data)
        reliable_speeds = []
        probe.node.create_subscription(JointState, 'thrusters/shaft_speed',
                                       reliable_speeds.append, reliable)
        # the driver publishes from start-up, idle or not: wait until discovery has matched
        assert wait_until(lambda: all(probe.all(t) for t in MEASURED) and reliable_speeds
                          and probe.node.count_subscribers('cmd_wrench') > 0, 20)
        t0, n_reliable = time.monotonic(), len(reliable_speeds)
        probe.command([100.0, 0.0, 0.0, 0.0, 0.0, 20.0], duration=1.5)
        for topic in MEASURED:
            assert len(probe.since(topic, t0)) >= 20, topic
        assert any(abs(v) > 1.0 for v in probe.last('thrusters/shaft_speed').velocity)
        assert probe.last('estimated_wrench').wrench.force.x > 50.0
        assert len(reliable_speeds) - n_reliable >= 20
        assert all(p.proc.poll() is None for p in pipeline.processes.values())
        # what the nodes offer and request, as discovery reports it
        # (a node of an earlier test may linger in the graph for a moment: check every one)
        for topic in MEASURED:
            infos = probe.node.get_publishers_info_by_topic(topic)
            assert infos, topic
            for info in infos:
                assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
                assert info.qos_profile.durability == DurabilityPolicy.VOLATILE, topic
        for topic, node in COMMANDS.items():
            infos = probe.node.get_subscriptions_info_by_topic(topic)
            assert node in {info.node_name for info in infos}, topic
            for info in infos:
                assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
                assert info.qos_profile.durability == DurabilityPolicy.VOLATILE, topic
        # a best-effort command publisher is not matched: commands must be sent reliably
        best_effort = probe.publisher(WrenchStamped, 'cmd_wrench', qos=qos_profile_sensor_data)
        reliable_pub = probe.publisher(WrenchStamped, 'cmd_wrench', qos=COMMAND_QOS)
        assert wait_until(lambda: reliable_pub.get_subscription_count() == 1, 10)
        assert best_effort.get_subscription_count() == 0
