"""What every node shares: parameters from the config schema, validated live
changes, rejection counters, diagnostics and ``main()``.

Parameters are declared from ``config.all_specs`` with descriptors, so
``ros2 param describe`` explains each one. Runtime changes are validated by
building a whole new ``SystemConfig`` in the on-set callback (a bad value is
rejected with the reason and the old config stays); the post-set callback
hands the new config to the node.
"""

from __future__ import annotations

import functools
import math
import os
import struct
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Callable

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException, ParameterUninitializedException)
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.subscription import Subscription
from rclpy.task import Future
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from .config import ConfigError, ParamSpec, SystemConfig, all_specs

# Commands as published: reliable, volatile (a late subscriber is never replayed old
# commands), shallow: the writer's history only serves repairs, and a repair older than 10
# commands is stale.
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
# Measured data: the system default (reliable, volatile, depth 10); best-effort
# (sensor-data) subscribers connect to it too.
MEASUREMENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)
# Subscriptions of the streams (commands and measurements, up to 2 kHz): deep enough to hold
# 50 ms at 2 kHz, since this 2-core VM now and then holds a process up for 5-30 ms (at depth
# 10, scripts/bench_pipeline.py lost commands in those stalls); working through a full queue
# takes a node about 20 ms. Commands are also bounded in time: one that has waited longer
# than command_max_age since the middleware received it is skipped as stale
# (``StaleCommands``).
STREAM_INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
# Both are volatile: a message published while no subscription is matched reaches nobody,
# now or later, so the nodes skip encoding and publishing it (`Publisher.
# get_subscription_count`, under a microsecond). At 100 Hz, each skipped topic saves a node
# about 30 us of a wake-up (measured), 0.3 % of a core.

DIAGNOSTICS_PERIOD = 1.0  # s, as diagnostic_updater's default
MAX_ABS_VALUE = 1e6  # larger wrench or speed components are rejected as implausible

_PARAM_TYPES = {
    'double': Parameter.Type.DOUBLE, 'double_array': Parameter.Type.DOUBLE_ARRAY,
    'integer': Parameter.Type.INTEGER, 'bool': Parameter.Type.BOOL,
    'string': Parameter.Type.STRING, 'string_array': Parameter.Type.STRING_ARRAY,
}


def descriptor_for(full_name: str, spec: ParamSpec) -> ParameterDescriptor:
    units = f' [{spec.units}]' if spec.units else ''
    text = spec.description + units
    constraints = []
    if spec.choices:
        constraints.append('one of: ' + ', '.join(spec.choices))
    if spec.exclusive_min and spec.kind == 'double':
        constraints.append(f'> {spec.min:g}')  # ROS ranges are closed
    if spec.length:
        constraints.append(f'{spec.length} elements')
    if spec.kind == 'double_array' and (spec.min is not None or spec.max is not None):
        # ROS ranges apply to scalars only: state the element range in words
        lo = -math.inf if spec.min is None else spec.min
        hi = math.inf if spec.max is None else spec.max
        constraints.append(f'each element in {"(" if spec.exclusive_min else "["}{lo:g}, '
                           f'{hi:g}]')
    d = ParameterDescriptor(name=full_name, type=_PARAM_TYPES[spec.kind].value,
                            description=text, read_only=spec.read_only,
                            additional_constraints='; '.join(constraints))
    if spec.kind == 'double' and (spec.min is not None or spec.max is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min) if spec.min is not None else -sys.float_info.max,
            to_value=float(spec.max) if spec.max is not None else sys.float_info.max,
            step=0.0)]
    elif spec.kind == 'integer' and spec.min is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.min),
                                        to_value=int(spec.max) if spec.max is not None
                                        else 2 ** 63 - 1, step=1)]
    return d


def _declare_one(node: Node, full_name: str, spec: ParamSpec):
    descriptor = descriptor_for(full_name, spec)
    default = spec.default
    if default is None:
        node.declare_parameter(full_name, _PARAM_TYPES[spec.kind], descriptor)
    else:
        if spec.kind == 'double_array':
            default = [float(v) for v in default]
        node.declare_parameter(full_name, default, descriptor)


def _current_values(node: Node, names: list[str]) -> dict:
    values = {}
    for full_name in names:
        try:
            values[full_name] = node.get_parameter(full_name).value
        except ParameterUninitializedException:
            values[full_name] = None
    return values


class RejectCounter:
    """Counts rejected inputs by topic and reason; logs each reason throttled."""

    def __init__(self, node: Node, throttle: float = 2.0):
        self._logger = node.get_logger()
        self._throttle = throttle
        self.counts: Counter = Counter()

    def reject(self, topic: str, reason: str) -> None:
        self.counts[topic] += 1
        self._logger.warning(f'rejected {topic}: {reason} ({self.counts[topic]} so far)',
                             throttle_duration_sec=self._throttle)

    @property
    def total(self) -> int:
        return sum(self.counts.values())


def waited_longer_than(info: dict, seconds: float) -> bool:
    """Whether a message has waited longer than ``seconds`` since the middleware received it
    (``received_timestamp``: this host's system clock; absent or 0 if the rmw has none)."""
    received = info.get('received_timestamp', 0)
    return received > 0 and time.time_ns() - received > seconds * 1e9


class StaleCommands:
    """Skips the commands of one topic that waited longer than ``command_max_age``; counts
    them and logs (throttled)."""

    def __init__(self, node: Node, topic: str, throttle: float = 2.0):
        self._logger = node.get_logger()
        self._topic = topic
        self._throttle = throttle
        self.count = 0

    def skip(self, info: dict, max_age: float) -> bool:
        if not waited_longer_than(info, max_age):
            return False
        self.count += 1
        self._logger.warning(f'skipped a stale {self._topic} command: it waited over '
                             f'{max_age * 1e3:g} ms after arriving ({self.count} so far)',
                             throttle_duration_sec=self._throttle)
        return True


def is_finite_and_plausible(values: np.ndarray) -> bool:
    # on Python floats (tolist), the quickest here; NaN fails the comparison, +-inf the bound
    return all(abs(v) <= MAX_ABS_VALUE for v in values.tolist())


class ThrusterNode(Node):
    """Base of the three nodes: owns the config and its parameters."""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.rejects = RejectCounter(self)
        # Watchdogs time arrivals on the steady clock, wall or sim time may jump: read as
        # time.monotonic_ns() (CLOCK_MONOTONIC, as this clock's) where a rclpy Time object
        # per call would cost more than the callback's own work.
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._clock_handle = self.get_clock().handle
        self.declare_parameter('thruster_names', Parameter.Type.STRING_ARRAY,
                               descriptor_for('thruster_names', dict(all_specs([]))[
                                   'thruster_names']))
        try:
            names = list(self.get_parameter('thruster_names').value)
        except ParameterUninitializedException:
            raise ConfigError('thruster_names', 'is required but not set (pass a params '
                                                'file such as config/sauvim.yaml)') from None
        self._param_names = []
        for full_name, spec in all_specs(names):
            if full_name == 'thruster_names':
                continue
            _declare_one(self, full_name, spec)
            self._param_names.append(full_name)
        self._param_names.append('thruster_names')
        self.config = SystemConfig.from_parameters(_current_values(self, self._param_names))
        self._pending: SystemConfig | None = None
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)

    def now_ns(self) -> int:
        """The node clock (ROS or simulated time) in ns: ``get_clock().now()`` without the
        rclpy Time it builds, a quarter of the cost on the hot paths."""
        with self._clock_handle:
            return self._clock_handle.get_now().nanoseconds

    def warn_unknown_parameters(self) -> None:
        """Name every override (params file or -p) that the node did not declare: a typo."""
        for key in sorted(self._parameter_overrides):  # rclpy keeps the start-up overrides
            if not self.has_parameter(key) and not key.startswith('qos_overrides.'):
                self.get_logger().warning(f"unknown parameter '{key}' ignored")

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in self._param_names}
        if not changes:
            self._pending = None
            return SetParametersResult(successful=True)
        try:
            self._pending = self.config.with_values(changes)
        except ConfigError as err:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        if self._pending is not None:
            self.config, self._pending = self._pending, None
            self.on_config(self.config)

    def on_config(self, cfg: SystemConfig) -> None:
        """A new validated configuration is in force (override to rebuild)."""

    def diagnostic_statuses(self) -> list[DiagnosticStatus]:
        """Statuses for /diagnostics (override to add the node's own)."""
        return []

    def status(self, task: str, level: bytes, message: str, values: dict) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=level, name=f'{self.get_name()}: {task}', message=message,
            hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self.diagnostic_statuses()
        self.diagnostics_pub.publish(msg)


_START_ERRORS = (ConfigError, ParameterException, InvalidParameterTypeException,
                 InvalidParameterValueException, ParameterUninitializedException)


# Executor of the node executables: 'events' (rclpy's EventsExecutor, dispatching from C++:
# less than half the CPU per message of the SingleThreadedExecutor, see the speed benchmark)
# or 'single'.
EXECUTOR_ENV = 'SAUVIM_EXECUTOR'
SPIN_SLICE = 1.0  # s per EventsExecutor call; shutdown wakes it at once


def spin(nodes: list[Node]) -> None:
    """Spin ``nodes`` in one executor until the context shuts down (SIGINT/SIGTERM).

    EventsExecutor as this rclpy (7.1.6 wheels) ships it: ``spin()`` without a timeout
    never dispatches (it waits until ``steady_clock::time_point::max()``, which the
    condition-variable wait overflows into a busy loop that starves the queue), while any
    finite timeout works, so it runs in slices; and it passes ``(msg, info)`` as one tuple
    to a callback that takes message info, so those callbacks are adapted.
    """
    kind = os.environ.get(EXECUTOR_ENV, 'events')
    if kind not in ('events', 'single'):
        raise ConfigError(EXECUTOR_ENV, f"is '{kind}', not one of: events, single")
    if kind == 'single':
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        executor.spin()
        return
    executor = EventsExecutor()
    for node in nodes:
        for sub in node.subscriptions:
            if sub._callback_type is Subscription.CallbackType.WithMessageInfo:
                sub._callback = _info_as_one_tuple(sub._callback)  # the setter re-derives
        executor.add_node(node)
    never = Future()
    while rclpy.ok():
        executor.spin_until_future_complete(never, timeout_sec=SPIN_SLICE)


def _info_as_one_tuple(callback: Callable) -> Callable:
    def adapted(*args):
        return callback(*(args[0] if len(args) == 1 else args))
    return adapted


# The nodes' Fast DDS profile (its comments say what it changes and why). Fast DDS reads a
# profile from FASTRTPS_DEFAULT_PROFILES_FILE, else ./DEFAULT_FASTRTPS_PROFILES.xml; a user's
# either wins, and the variable set empty means Fast DDS's own defaults (Fast DDS itself
# would log an error for the empty path, so it is removed).
FASTDDS_PROFILE = Path(__file__).with_name('fastdds_profile.xml')
FASTDDS_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
_FASTDDS_DEFAULT_FILE = 'DEFAULT_FASTRTPS_PROFILES.xml'


def use_fastdds_profile(environ=os.environ, cwd: str = '.') -> bool:
    """Point Fast DDS at FASTDDS_PROFILE unless the user has a profile; whether it did.
    Before rclpy.init: Fast DDS reads the profile when the first participant is created."""
    if environ.get(FASTDDS_PROFILE_ENV) == '':
        del environ[FASTDDS_PROFILE_ENV]
        return False
    if FASTDDS_PROFILE_ENV in environ or Path(cwd, _FASTDDS_DEFAULT_FILE).exists():
        return False
    environ[FASTDDS_PROFILE_ENV] = str(FASTDDS_PROFILE)
    return True


def run_nodes(factories: list[Callable[[], Node]], args=None) -> int:
    """Create the nodes, spin them in one executor until SIGINT/SIGTERM; exit code."""
    use_fastdds_profile()
    rclpy.init(args=args)
    nodes: list[Node] = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
            if isinstance(nodes[-1], ThrusterNode):
                nodes[-1].warn_unknown_parameters()
        spin(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _START_ERRORS as err:
        print(f'sauvim_thrusters: configuration error: {err}', file=sys.stderr)
        code = 2
    except Exception:
        # SIGINT/SIGTERM shut the context down under a call in progress (node start-up or a
        # callback) and that call failed on the dead context: a normal stop.
        if rclpy.ok():
            raise
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def main_for(factory: Callable[[], Node]) -> Callable[[], None]:
    def main(args=None):
        sys.exit(run_nodes([factory], args))
    return main


class JointStateReader:
    """One field of a JointState keyed by thruster name, in config order.

    ``read`` returns the values or a rejection reason (str): unknown, missing or
    duplicated names, a length that does not match, or a non-finite value.
    """

    def __init__(self, names, field: str):
        self.names = list(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.field = field

    def read(self, msg):
        """``msg``: a JointState, a DecodedJointState, or None (undecodable bytes)."""
        if msg is None:
            return 'not a JointState (undecodable message)'
        values = getattr(msg, self.field)
        names = msg.name if isinstance(msg, DecodedJointState) else list(msg.name)
        if len(values) != len(names):
            return f'{len(names)} names but {len(values)} {self.field} values'
        if names != self.names:
            if len(set(names)) != len(names):
                return 'duplicated thruster names'
            unknown = [n for n in names if n not in self.index]
            if unknown:
                return f'unknown thruster name(s): {", ".join(unknown[:4])}'
            if len(names) != len(self.names):
                missing = [n for n in self.names if n not in set(names)]
                return f'missing thruster name(s): {", ".join(missing[:4])}'
        out = np.array(values, dtype=float)
        if not is_finite_and_plausible(out):
            return f'non-finite or implausibly large {self.field} value'
        if names != self.names:
            out = out[[names.index(n) for n in self.names]]
        return out


def wrench_to_array(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])


def fill_wrench(msg: WrenchStamped, values) -> None:
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in values)


# --- messages as the bytes the middleware carries ------------------------------------------
# Most of what a message costs in rclpy is the Python message: building one, converting it
# to C and serialising it on publish, deserialising it into fresh Python objects on receipt.
# The hot topics skip that: publishers send serialised bytes from a template (stamp and
# float fields filled in), raw subscriptions read the CDR straight into numpy views. The
# layouts are checked once against rclpy's own serialiser (the rmw's CDR); if the check
# fails, the ordinary message path is taken, as it is for a message in another encoding.

_CDR_LE = b'\x00\x01'  # encapsulation of little-endian plain CDR
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_EMPTY = np.zeros(0)
_JOINT_STATE_FIELDS = ('position', 'velocity', 'effort')
_MALFORMED = (struct.error, ValueError, UnicodeDecodeError)


def _align(p: int, size: int) -> int:
    """Offset ``p`` aligned to ``size``, relative to the payload after the 4-byte header."""
    return 4 + ((p - 4 + size - 1) & -size)


def _string(data: bytes, p: int) -> tuple[str, int]:
    p = _align(p, 4)
    length = _U32.unpack_from(data, p)[0]  # with the terminating NUL
    start = p + 4
    if start + length > len(data):
        raise ValueError('string beyond the message')
    return data[start:start + max(length - 1, 0)].decode(), start + length


def _doubles(data: bytes, p: int) -> tuple[np.ndarray, int, int]:
    """(values, offset of the first value, offset after) of a float64 sequence."""
    p = _align(p, 4)
    count = _U32.unpack_from(data, p)[0]
    if not count:
        return _EMPTY, p + 4, p + 4
    start = _align(p + 4, 8)
    return np.frombuffer(data, dtype='<f8', count=count, offset=start), start, start + 8 * count


class DecodedJointState:
    """A JointState read from its bytes: stamp, frame, names, read-only float arrays."""

    __slots__ = ('sec', 'nanosec', 'frame_id', 'name', 'position', 'velocity', 'effort',
                 'offsets')

    @property
    def stamp_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec


def _parse_names(data: bytes) -> tuple[str, list[str], int]:
    """(frame_id, names, offset after them) of JointState bytes."""
    frame, p = _string(data, 12)
    p = _align(p, 4)
    count = _U32.unpack_from(data, p)[0]
    if count > len(data):
        raise ValueError('name count beyond the message')
    p += 4
    names = []
    for _ in range(count):
        name, p = _string(data, p)
        names.append(name)
    return frame, names, p


def _parse_fields(data: bytes, frame: str, names: list[str], p: int) -> DecodedJointState:
    """The rest of JointState bytes, from offset ``p`` after the names."""
    out = DecodedJointState()
    out.sec, out.nanosec = _STAMP.unpack_from(data, 4)
    out.frame_id, out.name, out.offsets = frame, names, {}
    for field in _JOINT_STATE_FIELDS:
        values, out.offsets[field], p = _doubles(data, p)
        setattr(out, field, values)
    return out


def _parse_joint_state(data: bytes) -> DecodedJointState:
    return _parse_fields(data, *_parse_names(data))


def _from_message(msg: JointState) -> DecodedJointState:
    out = DecodedJointState()
    out.sec, out.nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
    out.frame_id = msg.header.frame_id
    out.name = list(msg.name)
    for field in _JOINT_STATE_FIELDS:
        setattr(out, field, np.asarray(getattr(msg, field), dtype=float))
    out.offsets = {}
    return out


class JointStateDecoder:
    """Reads the JointState bytes of a raw subscription.

    Frame and names are decoded again only when their bytes differ from the last
    message's (a stream keeps them); callers must not modify the names list.
    """

    def __init__(self):
        self._names = None

    def decode(self, data: bytes) -> DecodedJointState | None:
        """None for bytes that are not a JointState."""
        if data[:2] == _CDR_LE and wire_layout_holds():
            try:
                cached = self._names
                if cached is not None and data.startswith(cached[0], 12):
                    frame, names, p = cached[1], cached[2], 12 + len(cached[0])
                else:
                    frame, names, p = _parse_names(data)
                    self._names = (data[12:p], frame, names)
                return _parse_fields(data, frame, names, p)
            except _MALFORMED:
                pass  # not the layout expected: the serialiser judges
        msg = _deserialize(data, JointState)
        return None if msg is None else _from_message(msg)


def _parse_wrench(data: bytes) -> tuple[int, int, str, np.ndarray]:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    frame, p = _string(data, 12)
    return sec, nanosec, frame, np.frombuffer(data, dtype='<f8', count=6, offset=_align(p, 8))


def decode_wrench(data: bytes) -> tuple[int, int, str, np.ndarray] | None:
    """(sec, nanosec, frame_id, [Fx, Fy, Fz, Mx, My, Mz]) of a raw WrenchStamped; None
    for bytes that are not one."""
    if data[:2] == _CDR_LE and wire_layout_holds():
        try:
            return _parse_wrench(data)
        except _MALFORMED:
            pass
    msg = _deserialize(data, WrenchStamped)
    if msg is None:
        return None
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            wrench_to_array(msg.wrench))


def _deserialize(data: bytes, msg_type):
    """The message, or None for bytes the serialiser refuses (a raw subscription gets
    whatever a publisher sent; the node rejects it and keeps running)."""
    try:
        return deserialize_message(data, msg_type)
    except Exception:  # noqa: BLE001 -- the rmw's error types vary; any failure is a reject
        return None


class _Template:
    """A serialised message whose stamp and float64 runs are overwritten per publish."""

    def __init__(self, msg, runs: list[tuple[int, int]]):
        self.data = bytearray(serialize_message(msg))
        self.view = memoryview(self.data)
        self.slices = [slice(start, start + 8 * count) for start, count in runs]

    def fill(self, sec: int, nanosec: int, values) -> bytes:
        _STAMP.pack_into(self.data, 4, sec, nanosec)
        for where, v in zip(self.slices, values, strict=True):
            self.view[where] = np.asarray(v, dtype='<f8').tobytes()  # a wrong length raises
        return bytes(self.data)


class JointStateEncoder:
    """JointState of fixed names and frame; ``encode`` fills the stamp and ``fields``.

    Returns what a publisher takes: serialised bytes, or (no wire layout) the message.
    """

    def __init__(self, names, frame_id: str, fields: tuple[str, ...] = ('effort',),
                 wire: bool | None = None):
        self.names = list(names)
        self.fields = tuple(fields)
        n = len(self.names)
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.name = self.names
        for field in self.fields:
            setattr(msg, field, [0.0] * n)
        self._message = msg
        self._template = None
        if wire_layout_holds() if wire is None else wire:
            layout = _parse_joint_state(serialize_message(msg))
            self._template = _Template(msg, [(layout.offsets[f], n) for f in self.fields])

    def encode(self, sec: int, nanosec: int, *values) -> bytes | JointState:
        if self._template is not None:
            return self._template.fill(sec, nanosec, values)
        msg = self._message
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        for field, v in zip(self.fields, values, strict=True):
            setattr(msg, field, np.asarray(v, dtype=float).tolist())
        return msg


class WrenchEncoder:
    """WrenchStamped of a fixed frame; ``encode`` fills the stamp and the six components."""

    def __init__(self, frame_id: str, wire: bool | None = None):
        msg = WrenchStamped()
        msg.header.frame_id = frame_id
        self._message = msg
        self._template = None
        if wire_layout_holds() if wire is None else wire:
            _, p = _string(serialize_message(msg), 12)
            self._template = _Template(msg, [(_align(p, 8), 6)])

    def encode(self, sec: int, nanosec: int, values) -> bytes | WrenchStamped:
        if self._template is not None:
            return self._template.fill(sec, nanosec, (values,))
        msg = self._message
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        fill_wrench(msg, values)
        return msg


@functools.cache
def wire_layout_holds() -> bool:
    """Do the hand-read layouts match rclpy's serialiser here, both ways?

    Asked once, when the first node needs it: the serialiser loads the middleware, which
    must not happen before rclpy.init (a participant started early is not discovered).
    """
    try:
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = 1_700_000_123, 456_789
        js.header.frame_id = 'odd_frame'
        js.name = ['a', 'bb', 'ccc', 'dddd', 'eeeee']
        js.position = [1.5]
        js.effort = [-2.25, 3.0e-300, 7.0, 1e6, -0.0]
        data = serialize_message(js)
        if data[:2] != _CDR_LE:
            return False
        got = _parse_joint_state(data)
        if ((got.sec, got.nanosec, got.frame_id, got.name) != (
                1_700_000_123, 456_789, 'odd_frame', js.name)
                or got.position.tolist() != [1.5] or len(got.velocity)
                or got.effort.tolist() != js.effort.tolist()):
            return False
        encoder = JointStateEncoder(js.name, 'f', ('velocity', 'effort'), wire=True)
        back = deserialize_message(encoder.encode(5, 6, [1.0, 2, 3, 4, 5], [-1.0, 0, 0, 0, 9]),
                                   JointState)
        if ((back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id,
             back.name) != (5, 6, 'f', js.name) or back.velocity.tolist() != [1, 2, 3, 4, 5]
                or back.effort.tolist() != [-1, 0, 0, 0, 9] or len(back.position)):
            return False
        ws = WrenchStamped()
        ws.header.stamp.sec, ws.header.stamp.nanosec = 7, 8
        ws.header.frame_id = 'frame_of_nine'
        values = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0]
        fill_wrench(ws, values)
        sec, nanosec, frame, wrench = _parse_wrench(serialize_message(ws))
        if (sec, nanosec, frame, wrench.tolist()) != (7, 8, 'frame_of_nine', values):
            return False
        back = deserialize_message(WrenchEncoder('b', wire=True).encode(3, 4, values),
                                   WrenchStamped)
        return ((back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id,
                 wrench_to_array(back.wrench).tolist()) == (3, 4, 'b', values))
    except _MALFORMED:
        return False
