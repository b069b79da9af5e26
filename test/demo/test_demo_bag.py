"""sauvim_demo --bag: a rosbag2 folder (metadata.yaml + MCAP) read back with rosbags: every
topic of the loop, the message counts the demo reports, and the stamps."""

import os
import subprocess

import pytest
import yaml

from support import executable

rosbags = pytest.importorskip('rosbags', reason='sauvim_demo --bag needs rosbags '
                                                '(requirements.txt)')
from rosbags.highlevel import AnyReader  # noqa: E402

from sauvim_thrusters.demo.bag import ros_distro  # noqa: E402

# What the three nodes and the demo publish during a run (diagnostics included).
LOOP_TOPICS = {
    '/cmd_wrench', '/thrusters/cmd_voltage', '/thrusters/cmd_thrust',
    '/allocation/achieved_wrench', '/allocation/shortfall', '/allocation/saturated',
    '/thrusters/shaft_speed', '/thrusters/true_thrust', '/thrusters/motor_current',
    '/estimated_wrench', '/thrusters/estimated_thrust', '/thrusters/availability',
    '/diagnostics',
}


def reported_counts(stdout: str) -> dict[str, int]:
    lines = stdout.split('bag written to', 1)[1].splitlines()[1:]
    counts = {}
    for line in lines:
        parts = line.split()
        if len(parts) != 2 or not parts[0].startswith('/'):
            break
        counts[parts[0]] = int(parts[1])
    return counts


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp('bag') / 'run'
    result = subprocess.run([executable('sauvim_demo'), '--steps', '7-8', '--step-time', '1',
                             '--plot', '', '--bag', str(bag)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return bag, reported_counts(result.stdout)


def test_the_bag_is_a_rosbag2_folder_with_mcap_storage(recorded):
    bag, _ = recorded
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['version'] == 9
    # the distro of the messages, as ros2 bag record writes it (rosbags would say 'rosbags')
    assert meta['ros_distro'] == (os.environ.get('ROS_DISTRO') or 'jazzy')
    files = meta['relative_file_paths']
    assert len(files) == 1 and files[0].endswith('.mcap') and (bag / files[0]).is_file()


def test_every_topic_is_there_with_the_counts_the_demo_reported(recorded):
    bag, counts = recorded
    assert LOOP_TOPICS <= set(counts)
    with AnyReader([bag]) as reader:
        in_bag = {}
        for c in reader.connections:
            in_bag[c.topic] = in_bag.get(c.topic, 0) + c.msgcount
        read = {}
        for connection, _, _ in reader.messages():
            read[connection.topic] = read.get(connection.topic, 0) + 1
    assert in_bag == counts
    assert read == {topic: n for topic, n in counts.items() if n}  # a topic may stay silent
    # 50 Hz commands and 100 Hz shaft speeds over two steps of at least 1 s each
    assert counts['/cmd_wrench'] >= 80 and counts['/thrusters/shaft_speed'] >= 160


LATCHED = ('/thrusters/availability', '/allocation/wrench_limits/max',
           '/allocation/wrench_limits/min')


def test_every_message_decodes_and_its_stamps_are_in_the_run(recorded):
    bag, _ = recorded
    with AnyReader([bag]) as reader:
        start, end = reader.start_time, reader.end_time
        last = {}
        checked = set()
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            assert start <= timestamp <= end
            assert timestamp >= last.get(connection.topic, 0)  # receive order
            last[connection.topic] = timestamp
            header = getattr(msg, 'header', None)
            # latched topics keep the stamp of when their value was set, maybe before the bag
            if header is not None and connection.topic not in LATCHED:
                stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
                # stamped by a node or the demo on the same clock, before it was received
                assert start - 2_000_000_000 < stamp <= timestamp + 1_000_000, connection.topic
                checked.add(connection.topic)
            if connection.msgtype == 'sensor_msgs/msg/JointState' and \
                    connection.topic != '/thrusters/availability':
                assert len(msg.name) == 8
    assert {'/cmd_wrench', '/estimated_wrench', '/thrusters/shaft_speed',
            '/thrusters/cmd_voltage'} <= checked


def test_the_distro_is_ros_distro_when_set_else_the_wheels_jazzy():
    assert ros_distro({'ROS_DISTRO': 'rolling'}) == 'rolling'
    assert ros_distro({}) == ros_distro({'ROS_DISTRO': ' '}) == 'jazzy'


def test_the_bag_folder_must_be_new(tmp_path):
    result = subprocess.run([executable('sauvim_demo'), '--bag', str(tmp_path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and 'exists; give a new folder' in result.stderr
