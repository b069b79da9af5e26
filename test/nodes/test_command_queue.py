"""The command queues of allocator_node (cmd_wrench) and thruster_driver_node (cmd_voltage):
deep enough that a stall of the node loses no command, bounded in time by
``command_max_age``.

The node is held up (SIGSTOP) while a burst is published, then let go: the burst reaches
its queue at once and the later commands of it wait there while the node works through the
earlier ones. With a generous ``command_max_age`` every one is handled; with 1 ms the ones
that waited longer are skipped and counted as stale; none is lost either way.
"""

import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.ros.qos import STREAM_INPUT_QOS
from support import CONFIG, NodeProcess, wait_until, wrench_msg

CFG = load_config(str(CONFIG))
BURST = 80  # commands, fewer than the queue holds
assert BURST < STREAM_INPUT_QOS.depth
SETTLE = 15.0  # s: generous, the machine is shared
STALL = 0.3  # s the node is held up
# A writer that keeps the whole burst, so the probe's side loses none of it either.
BURST_QOS = QoSProfile(depth=BURST, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)


def wrench_command(k: int):
    return wrench_msg([10.0 + k, 0.0, 0.0, 0.0, 0.0, 1.0])


def voltage_command(k: int):
    msg = JointState()
    msg.name = list(CFG.names)
    msg.effort = [0.01 * (k % 100)] * len(CFG.names)
    return msg


# node -> (input topic, message type, k-th command, diagnostic task holding the counters)
NODES = {
    'allocator_node': ('cmd_wrench', WrenchStamped, wrench_command, 'allocation'),
    'thruster_driver_node': ('thrusters/cmd_voltage', JointState, voltage_command, 'watchdog'),
}


def counters_after_burst(probe, node: str, max_age: float) -> tuple[dict, str]:
    """Hold the node up, send it BURST commands, let it go: its counters once it has settled
    them all, and its output."""
    topic, msg_type, make, task = NODES[node]
    ns = f'/queue_{node[:5]}_{time.monotonic_ns() % 10**6}'
    params = {'command_max_age': max_age, 'command_timeout': 10.0}
    process = NodeProcess(node, namespace=ns, params=params)
    reports = []

    def on_diagnostics(msg):
        for status in msg.status:
            if status.hardware_id == f'{ns}/{node}' and status.name == f'{node}: {task}':
                reports.append({kv.key: kv.value for kv in status.values})
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    pub = probe.publisher(msg_type, f'{ns}/{topic}', qos=BURST_QOS)
    try:
        assert wait_until(lambda: pub.get_subscription_count() > 0, SETTLE), process.output()
        time.sleep(0.5)  # let the node's side match too
        messages = [serialize_message(make(k)) for k in range(BURST)]
        process.proc.send_signal(signal.SIGSTOP)
        try:
            for data in messages:
                pub.publish(data)
            time.sleep(STALL)
        finally:
            process.proc.send_signal(signal.SIGCONT)

        def settled():
            return reports and (int(reports[-1]['commands'])
                                + int(reports[-1]['stale_commands'])) >= BURST
        wait_until(settled, SETTLE)
        assert reports, f'no diagnostics from {node}:\n{process.output()}'
    finally:
        assert process.stop() == 0, process.output()
        assert 'Traceback' not in process.output()
    counters = {key: int(reports[-1][key])
                for key in ('commands', 'stale_commands', 'rejected_messages')}
    return counters, process.output()


@pytest.mark.parametrize('node', list(NODES))
def test_a_burst_is_queued_whole(probe, node):
    counters, output = counters_after_burst(probe, node, max_age=10.0)
    assert 'skipped a stale' not in output
    assert counters == {'commands': BURST, 'stale_commands': 0, 'rejected_messages': 0}


@pytest.mark.parametrize('node', list(NODES))
def test_commands_that_waited_too_long_are_skipped_as_stale(probe, node):
    counters, output = counters_after_burst(probe, node, max_age=0.001)
    print(f'{node}, burst of {BURST} with command_max_age 1 ms: {counters}')
    assert counters['stale_commands'] > 0, counters
    assert counters['commands'] + counters['stale_commands'] == BURST, counters
    assert counters['rejected_messages'] == 0, counters
    assert 'skipped a stale' in output  # logged, throttled
