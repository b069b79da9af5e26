"""What every node shares: parameters from the config schema, validated live
changes, rejection counters, diagnostics and ``main()``.

Parameters are declared from ``config.all_specs`` with descriptors, so
``ros2 param describe`` explains each one. Runtime changes are validated by
building a whole new ``SystemConfig`` in the on-set callback (a bad value is
rejected with the reason and the old config stays); the post-set callback
hands the new config to the node.
"""

from __future__ import annotations

import math
import sys
from collections import Counter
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
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from .config import ConfigError, ParamSpec, SystemConfig, all_specs

# Commands: reliable, shallow, so a late subscriber or a burst never replays stale commands.
COMMAND_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
# Measured data: the system default (reliable, volatile, depth 10); best-effort
# (sensor-data) subscribers connect to it too.
MEASUREMENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)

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


def is_finite_and_plausible(values) -> bool:
    return all(math.isfinite(v) and abs(v) <= MAX_ABS_VALUE for v in values)


class ThrusterNode(Node):
    """Base of the three nodes: owns the config and its parameters."""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.rejects = RejectCounter(self)
        # Watchdogs time arrivals on the steady clock: wall or sim time may jump.
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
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


def run_nodes(factories: list[Callable[[], Node]], args=None) -> int:
    """Create the nodes, spin them in one executor until SIGINT/SIGTERM; exit code."""
    rclpy.init(args=args)
    nodes: list[Node] = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
            if isinstance(nodes[-1], ThrusterNode):
                nodes[-1].warn_unknown_parameters()
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        executor.spin()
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
        values = getattr(msg, self.field)
        names = list(msg.name)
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
        out = np.fromiter(values, dtype=float, count=len(values))
        if not np.all(np.isfinite(out)) or np.any(np.abs(out) > MAX_ABS_VALUE):
            return f'non-finite or implausibly large {self.field} value'
        if names != self.names:
            out = out[[names.index(n) for n in self.names]]
        return out


def joint_state(names, stamp, frame_id: str, field: str, values) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = names
    setattr(msg, field, values.tolist())
    return msg


def wrench_to_array(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])


def fill_wrench(msg: WrenchStamped, values) -> None:
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in values)
