"""thruster_markers_node: RViz markers of the commanded and the estimated thrust.

Inputs, JointState keyed by thruster name with the thrust in ``effort`` (N):
``thrusters/cmd_thrust`` (allocator) and ``thrusters/estimated_thrust`` (estimator);
optionally ``thrusters/availability`` (effort = available capacity 0..1, from a health
monitor). Output: ``thrusters/markers`` (visualization_msgs/MarkerArray) at ``markers.rate``
in the config frame_id, in four marker namespaces:

    thrusters          a sphere at each thruster, coloured by its commanded status
    commanded_thrust   an arrow from the thruster along its thrust direction (against it
                       for reverse thrust), markers.length_per_newton metres per newton
    estimated_thrust   the same for the estimated thrust, thinner and translucent
    labels             thruster name, commanded and estimated thrust, status

Status colours: ok (green commanded, blue estimated), derated (capacity below 1, yellow),
saturated (at a thrust bound max_forward_thrust / max_reverse_thrust x capacity, orange),
failed (capacity 0, red). The capacity is the one the allocator uses: the configured
thrusters.<name>.capacity, lowered by the latest availability message when
allocation.use_availability is true. A stream silent for STALE_AFTER is not drawn.

The thrusters are drawn where the config puts them; with ``geometry.source:
robot_description`` that is the robot description's geometry (the joints RViz's robot model
shows), redrawn when a new description arrives.

The geometry and colours are computed from plain arrays (``marker_array``), without a node.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..vehicle.config import SystemConfig
from ..ros.messages import JointStateReader
from ..ros.node_runtime import main_for
from ..ros.node_support import ThrusterNode
from ..ros.qos import MEASUREMENT_QOS

# The node's topics, for --help (entry_points reads this literal from the source).
TOPICS = {
    'subscribes': {
        'robot_description': 'std_msgs/String (latched): URDF, with geometry.source '
                             'robot_description',
        'thrusters/cmd_thrust': 'sensor_msgs/JointState: effort = commanded thrust (N)',
        'thrusters/estimated_thrust': 'sensor_msgs/JointState: effort = estimated thrust (N)',
        'thrusters/availability': 'sensor_msgs/JointState: effort = capacity 0..1',
    },
    'publishes': {
        'thrusters/markers': 'visualization_msgs/MarkerArray: thrusters and thrust arrows',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray',
    },
}

STALE_AFTER = 1.0  # s; the allocator republishes at least every 0.1 s, the estimator at 100 Hz
# Within 1 % of a bound counts as at it: the allocator clips exactly, the estimate is quantised.
SATURATION_FRACTION = 0.01
AUTO_ARROW_FRACTION = 0.5  # automatic scale: the largest bound is half the thruster spread
SHAFT_FRACTION = 0.04  # arrow shaft diameter per full-scale arrow length
MIN_DRAWN_LENGTH = 1e-4  # m; shorter arrows are deleted rather than drawn degenerate

OK, DERATED, SATURATED, FAILED = 'ok', 'derated', 'saturated', 'failed'
COLOURS = {  # RGB
    OK: (0.15, 0.75, 0.2),
    DERATED: (1.0, 0.85, 0.0),
    SATURATED: (1.0, 0.45, 0.0),
    FAILED: (0.9, 0.0, 0.0),
}
ESTIMATED_OK_COLOUR = (0.2, 0.5, 1.0)
ESTIMATED_ALPHA = 0.6
ESTIMATED_SHAFT_SCALE = 0.6
NAMESPACES = ('thrusters', 'commanded_thrust', 'estimated_thrust', 'labels')
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)


@dataclass(frozen=True)
class Layout:
    """What the markers need from the config, as arrays in thruster order."""

    names: tuple[str, ...]
    positions: np.ndarray  # (n, 3) m
    directions: np.ndarray  # (n, 3) unit
    max_forward_thrust: np.ndarray  # (n,) N
    max_reverse_thrust: np.ndarray  # (n,) N
    capacity: np.ndarray  # (n,) configured

    @staticmethod
    def from_config(cfg: SystemConfig) -> 'Layout':
        return Layout(cfg.names, np.array([t.position for t in cfg.thrusters], dtype=float),
                      np.array([t.direction for t in cfg.thrusters], dtype=float),
                      cfg.column('max_forward_thrust'), cfg.column('max_reverse_thrust'),
                      cfg.column('capacity'))

    @property
    def full_scale_thrust(self) -> float:
        return float(max(self.max_forward_thrust.max(), self.max_reverse_thrust.max()))

    def auto_length_per_newton(self) -> float:
        """Metres per newton that draw the largest bound half as long as the thruster spread."""
        spread = float(np.max(np.linalg.norm(self.positions[:, None] - self.positions[None],
                                             axis=2)))
        return AUTO_ARROW_FRACTION * (spread if spread > 1e-6 else 1.0) / self.full_scale_thrust


def thrust_status(thrust: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  capacity: np.ndarray) -> list[str]:
    """Per-thruster status: failed > saturated > derated > ok."""
    at_bound = ((thrust >= upper * (1.0 - SATURATION_FRACTION))
                | (thrust <= lower * (1.0 - SATURATION_FRACTION)))
    return [FAILED if c <= 0.0 else SATURATED if b else DERATED if c < 1.0 else OK
            for c, b in zip(capacity, at_bound)]


def arrow_ends(layout: Layout, thrust: np.ndarray, length_per_newton: float) -> np.ndarray:
    """(n, 3) arrow tips: thruster position + direction x thrust x scale."""
    return layout.positions + layout.directions * (np.asarray(thrust) * length_per_newton)[:, None]


def label_text(name: str, commanded: float | None, estimated: float | None, status: str,
               capacity: float) -> str:
    def value(v):
        return '--' if v is None else f'{v:+.1f} N'
    text = f'{name}\ncmd {value(commanded)}  est {value(estimated)}'
    if status == DERATED:
        text += f'\nderated {capacity:.0%}'
    elif status != OK:
        text += '\n' + status
    return text


def _colour(rgb, alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))


def _point(xyz) -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def marker_array(layout: Layout, commanded: np.ndarray | None, estimated: np.ndarray | None,
                 capacity: np.ndarray, length_per_newton: float, frame_id: str,
                 stamp, lifetime: float) -> MarkerArray:
    """All markers for one refresh; ``None`` for a stream with no fresh data."""
    capacity = np.asarray(capacity, dtype=float)
    lower = -layout.max_reverse_thrust * capacity
    upper = layout.max_forward_thrust * capacity
    n = len(layout.names)
    shaft = SHAFT_FRACTION * layout.full_scale_thrust * length_per_newton
    life = Duration(sec=int(lifetime), nanosec=int((lifetime % 1.0) * 1e9))
    zero = np.zeros(n)
    cmd_status = thrust_status(zero if commanded is None else commanded, lower, upper, capacity)
    est_status = thrust_status(zero if estimated is None else estimated, lower, upper, capacity)
    out = MarkerArray()

    def marker(ns: str, i: int, kind: int) -> Marker:
        m = Marker(ns=ns, id=i, type=kind, action=Marker.ADD, lifetime=life, frame_locked=True)
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0
        out.markers.append(m)
        return m

    def arrows(ns, thrust, statuses, width, ok_colour, alpha):
        ends = None if thrust is None else arrow_ends(layout, thrust, length_per_newton)
        for i in range(n):
            m = marker(ns, i, Marker.ARROW)
            if ends is None or np.linalg.norm(ends[i] - layout.positions[i]) < MIN_DRAWN_LENGTH:
                m.action = Marker.DELETE
                continue
            m.points = [_point(layout.positions[i]), _point(ends[i])]
            m.scale.x, m.scale.y, m.scale.z = width, 2.0 * width, 3.0 * width
            rgb = ok_colour if statuses[i] == OK else COLOURS[statuses[i]]
            m.color = _colour(rgb, alpha)

    for i in range(n):
        m = marker('thrusters', i, Marker.SPHERE)
        m.pose.position = _point(layout.positions[i])
        m.scale.x = m.scale.y = m.scale.z = 2.5 * shaft
        m.color = _colour(COLOURS[cmd_status[i]])
    arrows('commanded_thrust', commanded, cmd_status, shaft, COLOURS[OK], 1.0)
    arrows('estimated_thrust', estimated, est_status, ESTIMATED_SHAFT_SCALE * shaft,
           ESTIMATED_OK_COLOUR, ESTIMATED_ALPHA)
    for i, name in enumerate(layout.names):
        m = marker('labels', i, Marker.TEXT_VIEW_FACING)
        m.scale.z = 3.0 * shaft  # text height
        m.pose.position = _point(layout.positions[i] + np.array([0.0, 0.0, 2.0 * m.scale.z]))
        status = FAILED if FAILED in (cmd_status[i], est_status[i]) else (
            SATURATED if SATURATED in (cmd_status[i], est_status[i]) else cmd_status[i])
        m.text = label_text(name, None if commanded is None else float(commanded[i]),
                            None if estimated is None else float(estimated[i]), status,
                            float(capacity[i]))
        m.color = _colour((1.0, 1.0, 1.0)) if status == OK else _colour(COLOURS[status])
    return out


class _Stream:
    """Latest values of one input topic and when they arrived (steady clock, ns)."""

    def __init__(self):
        self.values: np.ndarray | None = None
        self.stamp = None
        self.arrival: int | None = None

    def fresh(self, now: int) -> np.ndarray | None:
        if self.arrival is None or now - self.arrival > STALE_AFTER * 1e9:
            return None
        return self.values


class ThrusterMarkersNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('thruster_markers_node', **kwargs)
        self.streams = {'cmd_thrust': _Stream(), 'estimated_thrust': _Stream()}
        self.availability: np.ndarray | None = None
        self.published = 0
        self.on_config(self.config)
        self.marker_pub = self.create_publisher(MarkerArray, 'thrusters/markers',
                                                MEASUREMENT_QOS)
        # Best effort and volatile: matches every publisher's QoS; a viewer can miss a frame.
        for topic in self.streams:
            self.create_subscription(JointState, 'thrusters/' + topic,
                                     lambda msg, t=topic: self.on_thrust(t, msg),
                                     qos_profile_sensor_data)
        # Availability is published on change and latched (estimator_node): a transient-local
        # subscription gets the current state on a late start; the best-effort one takes any
        # other publisher. A message that arrives on both is applied twice, to the same effect.
        for qos in (LATCHED_QOS, qos_profile_sensor_data):
            self.create_subscription(JointState, 'thrusters/availability', self.on_availability,
                                     qos)
        self.period = 1.0 / self.get_parameter('markers.rate').value
        # Refresh on the steady clock: the picture stays live while a simulator's clock pauses.
        self.create_timer(self.period, self.on_refresh, clock=self.steady_clock)

    def on_config(self, cfg: SystemConfig) -> None:
        self.layout = Layout.from_config(cfg)
        self.reader = JointStateReader(cfg.names, 'effort')

    def on_thrust(self, topic: str, msg: JointState) -> None:
        thrust = self.reader.read(msg)
        if isinstance(thrust, str):
            self.rejects.reject('thrusters/' + topic, thrust)
            return
        stream = self.streams[topic]
        stream.values, stream.stamp = thrust, msg.header.stamp
        stream.arrival = time.monotonic_ns()

    def on_availability(self, msg: JointState) -> None:
        capacity = self.reader.read(msg)
        if isinstance(capacity, str):
            self.rejects.reject('thrusters/availability', capacity)
            return
        if np.any((capacity < 0.0) | (capacity > 1.0)):
            self.rejects.reject('thrusters/availability', 'capacity outside 0..1')
            return
        self.availability = capacity

    def capacity(self) -> np.ndarray:
        """The capacity the allocator uses (availability only if allocation.use_availability)."""
        if self.availability is None or not self.config.use_availability:
            return self.layout.capacity
        return np.minimum(self.layout.capacity, self.availability)

    def length_per_newton(self) -> float:
        value = self.get_parameter('markers.length_per_newton').value
        return value if value > 0.0 else self.layout.auto_length_per_newton()

    def on_refresh(self) -> None:
        now = time.monotonic_ns()
        commanded = self.streams['cmd_thrust'].fresh(now)
        estimated = self.streams['estimated_thrust'].fresh(now)
        stamps = [s.stamp for s in self.streams.values() if s.fresh(now) is not None]
        stamp = (max(stamps, key=lambda t: (t.sec, t.nanosec)) if stamps
                 else self.get_clock().now().to_msg())
        self.marker_pub.publish(marker_array(
            self.layout, commanded, estimated, self.capacity(), self.length_per_newton(),
            self.config.frame_id, stamp, lifetime=3.0 * self.period))
        self.published += 1

    def diagnostic_statuses(self):
        now = time.monotonic_ns()
        drawn = [t for t, s in self.streams.items() if s.fresh(now) is not None]
        level = DiagnosticStatus.OK if drawn else DiagnosticStatus.WARN
        message = ('drawing ' + ' and '.join(drawn)) if drawn else 'no fresh thrust to draw'
        return [self.status('markers', level, message, {
            'marker_arrays': self.published,
            'availability_received': self.availability is not None,
            'rejected_messages': self.rejects.total})]


main = main_for(ThrusterMarkersNode, 'thruster_markers_node')

if __name__ == '__main__':
    main()
