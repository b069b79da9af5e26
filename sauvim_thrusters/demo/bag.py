"""sauvim_demo --bag: every topic of the run as a rosbag2 folder with MCAP storage.

Written with rosbags (pure Python, PyPI) since a venv user has no ``ros2 bag``: the folder
holds ``metadata.yaml`` and one ``.mcap`` file with ``ros2msg`` schemas, which ``ros2 bag
info``/``play``, Foxglove and PlotJuggler open. The messages are recorded as the middleware
delivers them (raw CDR, no decode and re-encode), stamped with their receive time, as
``ros2 bag record`` does; each topic is subscribed with a QoS that matches its publishers.
One change to the bytes: a JointState with empty position/velocity arrays arrives with 8
bytes past its end (Fast CDR's size estimate aligns the empty double sequences that the
serializer then does not pad); strict readers (rosbags allows 3 bytes of end padding) reject
that, so the recorder cuts a message to its end padded to 4 bytes. No field changes.
rosbags writes ``ros_distro: rosbags`` to metadata.yaml; the recorder puts the distro of the
messages there, as ``ros2 bag record`` does (``ROS_DISTRO`` when set, else jazzy, the distro of
the ROS 2 wheels the package runs on).
"""

from __future__ import annotations

import importlib
import os
import threading
from pathlib import Path

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# rosbag2's own version for Jazzy.
BAG_VERSION = 9
WHEELS_DISTRO = 'jazzy'


def ros_distro(environ=os.environ) -> str:
    return environ.get('ROS_DISTRO', '').strip() or WHEELS_DISTRO


def message_class(msgtype: str):
    """'sensor_msgs/msg/JointState' -> the Python message class."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _bag_time(duration: Duration):
    from rosbags.interfaces import QosTime
    sec, nsec = divmod(duration.nanoseconds, 1_000_000_000)
    return QosTime(int(sec), int(nsec))


def _bag_qos(profile: QoSProfile):
    """A publisher's offered QoS as rosbags writes it to metadata.yaml (same enum values)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability)
    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               _bag_time(profile.deadline), _bag_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)),
               _bag_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def recording_qos(offered: list[QoSProfile]) -> QoSProfile:
    """Reliable and transient local only where every publisher offers it (else nothing would
    match); deep enough that a stall of the recorder loses nothing."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class BagRecorder:
    """Subscribes ``node`` to every topic that has a publisher (call ``discover`` again to
    pick up new ones) and writes what arrives; ``close`` finishes the bag."""

    def __init__(self, node: Node, path: Path):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        self.node = node
        self.path = Path(path)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.lock = threading.Lock()
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.skipped: dict[str, str] = {}  # topic -> why it is not recorded
        self.subscriptions = []
        self.closed = False

    def discover(self) -> None:
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.connections or topic in self.skipped:
                continue
            offered = [info.qos_profile for info in
                       self.node.get_publishers_info_by_topic(topic)]
            if not offered:
                continue  # subscribers only (so far)
            msgtype = types[0]
            if msgtype not in self.typestore.fielddefs:
                self.skipped[topic] = f'{msgtype} is not a ROS 2 Jazzy type rosbags knows'
                continue
            with self.lock:
                connection = self.writer.add_connection(
                    topic, msgtype, typestore=self.typestore,
                    offered_qos_profiles=[_bag_qos(p) for p in offered])
                self.connections[topic] = connection
                self.counts[topic] = 0
            self.subscriptions.append(self.node.create_subscription(
                message_class(msgtype), topic, self._writer_for(topic),
                recording_qos(offered), raw=True))

    def without_slack(self, msgtype: str, data: bytes) -> bytes:
        """``data`` cut after its last field, padded to 4 bytes (see the module doc)."""
        msgdef = self.typestore.get_msgdef(msgtype)
        parse = msgdef.deserialize_cdr_le if data[1:2] == b'\x01' else msgdef.deserialize_cdr_be
        try:
            _, end = parse(memoryview(data)[4:], 0, msgdef.cls, self.typestore)
        except Exception:  # not ours to judge: record it as it came
            return data
        size = 4 + end + (-end % 4)
        return data[:size] if size < len(data) else data

    def _writer_for(self, topic: str):
        msgtype = self.connections[topic].msgtype

        def write(data: bytes) -> None:
            stamp = self.node.get_clock().now().nanoseconds
            data = self.without_slack(msgtype, data)
            with self.lock:
                if self.closed:
                    return
                self.writer.write(self.connections[topic], stamp, data)
                self.counts[topic] += 1
        return write

    def close(self) -> None:
        with self.lock:
            if self.closed:
                return
            self.closed = True
        for sub in self.subscriptions:
            self.node.destroy_subscription(sub)
        self.writer.close()
        set_ros_distro(self.path / 'metadata.yaml', ros_distro())


def set_ros_distro(metadata_path: Path, distro: str) -> None:
    """Replace rosbags' ``ros_distro: rosbags`` in a closed bag's metadata.yaml."""
    import yaml
    doc = yaml.safe_load(metadata_path.read_text())
    doc['rosbag2_bagfile_information']['ros_distro'] = distro
    metadata_path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))
