"""The nodes' ROS parameters, from the config schema (``param_schema.all_specs``).

Declared with descriptors, so ``ros2 param describe`` explains each one. An integer where a
double is expected (``command_timeout: 1`` in a params file, ``ros2 param set ... 1``) is
taken as that double, at start-up and on a live change, as the tools take it. Live changes
are validated by building a whole new ``SystemConfig`` (a bad value is rejected with the
reason and the old config stays); the post-set callback hands the new config on. A start-up
key that the node does not declare, a typo, is named with the closest known key: a
configuration error when the node uses that key, else a warning (``check_unknown_parameters``).
"""

from __future__ import annotations

import math
import sys
from typing import Callable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.param_schema import (PLANT_PREFIX, PLANT_USERS, all_specs, node_only_specs,
                                    nodes_using)
from ..vehicle.param_spec import ParamSpec
from ..vehicle.params_file import UnknownParameterError, unknown_key_message, unknown_keys
from .robot_description import DescriptionFollower, needs_topic

PARAM_TYPES = {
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
    d = ParameterDescriptor(name=full_name, type=PARAM_TYPES[spec.kind].value,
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


def as_declared_type(param: Parameter, kind: str) -> Parameter:
    """``param`` with an integer (array) value turned into the double (array) that ``kind``
    expects; any other parameter unchanged (rclpy then judges its type)."""
    if kind == 'double' and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if kind == 'double_array' and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in param.value])
    return param


def start_value(node: Node, full_name: str, spec: ParamSpec):
    """The start-up value of a parameter: its override (params file, -p) as the declared
    type, else the default; None when neither is set."""
    override = node._parameter_overrides.get(full_name)  # rclpy keeps the start-up overrides
    if override is not None:
        return as_declared_type(override, spec.kind).value
    if spec.kind == 'double_array' and spec.default is not None:
        return [float(v) for v in spec.default]
    return spec.default


def declare(node: Node, full_name: str, spec: ParamSpec) -> None:
    descriptor = descriptor_for(full_name, spec)
    value = start_value(node, full_name, spec)
    if value is None:
        node.declare_parameter(full_name, PARAM_TYPES[spec.kind], descriptor)
    else:
        node.declare_parameter(full_name, value, descriptor, ignore_override=True)


class ConfigParameters:
    """The config of a node as its parameters: declared, validated live, applied."""

    def __init__(self, node: Node, on_config: Callable[[SystemConfig], None],
                 node_name: str, description: DescriptionFollower | None = None):
        self._node = node
        self._on_config = on_config
        declare(node, 'thruster_names', dict(all_specs([]))['thruster_names'])
        try:
            names = list(node.get_parameter('thruster_names').value)
        except ParameterUninitializedException:
            names = None
        self.kinds = {}
        for full_name, spec in all_specs(names or []):
            if full_name != 'thruster_names':
                declare(node, full_name, spec)
            self.kinds[full_name] = spec.kind
        # The node's own parameters (the driver's faults.*, the markers node's markers.*):
        # declared from the same schema, so integers for doubles are taken there too; the
        # node validates and applies them itself.
        self.node_only_kinds = {}
        for full_name, spec in node_only_specs(names or [], node_name):
            declare(node, full_name, spec)
            self.node_only_kinds[full_name] = spec.kind
        for message in check_unknown_parameters(node, node_name):  # before a missing key
            node.get_logger().warning(message)
        if names is None:
            raise ConfigError('thruster_names', 'is required but not set (pass a params '
                                                'file such as config/sauvim.yaml)')
        # Only the driver simulates the thrusters: the other nodes leave out their sim.*
        # blocks, so that nothing there (a mistyped key) stops them.
        uses_plant = node_name in PLANT_USERS
        values = {name: _value_or_none(node, name) for name in self.kinds
                  if uses_plant or f'.{PLANT_PREFIX}' not in name}
        if needs_topic(values) and description is not None:
            self.config = description.wait(
                lambda text: SystemConfig.from_parameters(values, text))
        else:
            self.config = SystemConfig.from_parameters(values)
        self._pending: SystemConfig | None = None
        node.add_pre_set_parameters_callback(self._as_declared_types)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _as_declared_types(self, params: list[Parameter]) -> list[Parameter]:
        kinds = {**self.kinds, **self.node_only_kinds}
        return [as_declared_type(p, kinds[p.name]) if p.name in kinds else p for p in params]

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in self.kinds}
        if not changes:
            self._pending = None
            return SetParametersResult(successful=True)
        try:
            self._pending = self.config.with_values(changes)
        except ConfigError as err:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self._pending is not None:
            self.config, self._pending = self._pending, None
            self._on_config(self.config)


def _value_or_none(node: Node, name: str):
    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None


# Parameters of one node of the package only (the markers' drawing, the driver's injected
# faults): a params file for all the nodes (/**) has them; the node that declares a key of
# the group judges it.
NODE_OWN_PREFIXES = ('markers.', 'faults.', 'ardusub.')


def check_unknown_parameters(node: Node, node_name: str) -> list[str]:
    """Every start-up override (params file or -p) that the node did not declare, a typo,
    with the closest name the node knows: an UnknownParameterError (a ConfigError) when
    that name is one this node uses (it would run without the value meant for it), else a
    warning each (returned) saying that it is ignored."""
    declared = list(node._parameters)
    others = tuple(prefix for prefix in NODE_OWN_PREFIXES
                   if not any(name.startswith(prefix) for name in declared))
    overrides = {name: p.value for name, p in node._parameter_overrides.items()
                 if not name.startswith(others)}
    unknown = unknown_keys(overrides, extra_known=declared)
    # a typo beside the name it misspells leaves that value in force: only a warning
    needed = [(key, close) for key, close in unknown
              if close is not None and close not in overrides
              and node_name in nodes_using(close)]
    if needed:
        raise UnknownParameterError(needed)
    return [f'{unknown_key_message(key, close)} (ignored'
            + (')' if close is None
               else f': {node_name} does not use it)' if node_name not in nodes_using(close)
               else f': {close} is set too)')
            for key, close in unknown]
