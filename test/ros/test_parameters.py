"""Parameter introspection through the parameter services of the real node executables:
every parameter is described, ranged where it is a number, read-only where structural."""

import math
import sys
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.vehicle.param_schema import PLANT_PREFIX, all_specs
from support import CONFIG, NODES, NodeProcess, Pipeline

ALL_NODES = NODES + ('thruster_markers_node',)
# Declared by rclpy itself in every node; use_sim_time comes without a description.
ROS_DECLARED = {'use_sim_time', 'start_type_description_service'}
STRUCTURAL = ('frame_id', 'thruster_names', 'controlled_axes', 'publish_rate',
              'simulation_rate', 'speed_window', 'seed')
TYPES = {'double': ParameterType.PARAMETER_DOUBLE,
         'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
         'integer': ParameterType.PARAMETER_INTEGER, 'bool': ParameterType.PARAMETER_BOOL,
         'string': ParameterType.PARAMETER_STRING,
         'string_array': ParameterType.PARAMETER_STRING_ARRAY}


@pytest.fixture(scope='module')
def nodes(ros):
    with Pipeline(nodes=ALL_NODES) as pipeline:
        yield pipeline


def call(probe, srv_type, service: str, request, timeout: float = 15.0):
    client = probe.node.create_client(srv_type, service)
    try:
        assert client.wait_for_service(timeout_sec=timeout), f'{service} not available'
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), f'{service} did not answer'
        return future.result()
    finally:
        probe.node.destroy_client(client)


def describe(probe, node: str) -> dict:
    names = list(call(probe, ListParameters, f'/{node}/list_parameters',
                      ListParameters.Request()).result.names)
    descriptors = call(probe, DescribeParameters, f'/{node}/describe_parameters',
                       DescribeParameters.Request(names=names)).descriptors
    return {d.name: d for d in descriptors}


def set_value(probe, node: str, name: str, value: ParameterValue):
    request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
    return call(probe, SetParameters, f'/{node}/set_parameters', request).results[0]


def double(v: float) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)


@pytest.mark.parametrize('node', ALL_NODES)
def test_every_parameter_is_described_ranged_and_typed(nodes, probe, node):
    cfg = load_config(str(CONFIG))
    described = describe(probe, node)
    specs = dict(all_specs(cfg.names))
    assert set(specs) <= set(described), sorted(set(specs) - set(described))
    for name, d in described.items():
        assert d.type != ParameterType.PARAMETER_NOT_SET, name
        if name not in ROS_DECLARED:
            assert d.description.strip(), f'{node}: {name} has no description'
        if d.type in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER):
            assert d.floating_point_range or d.integer_range, f'{node}: {name} has no range'
    for name, spec in specs.items():
        d = described[name]
        assert d.type == TYPES[spec.kind], name
        assert d.read_only == spec.read_only, name
        if spec.units:
            assert d.description.endswith(f'[{spec.units}]'), name
        if spec.kind == 'double' and (spec.min is not None or spec.max is not None):
            (r,) = d.floating_point_range
            assert r.from_value == (spec.min if spec.min is not None else -sys.float_info.max)
            assert r.to_value == (spec.max if spec.max is not None else sys.float_info.max)
            if spec.exclusive_min:
                assert f'> {spec.min:g}' in d.additional_constraints, name
        if spec.kind == 'integer' and spec.min is not None:
            (r,) = d.integer_range
            assert r.from_value == spec.min, name
            assert r.to_value == (spec.max if spec.max is not None else 2 ** 63 - 1), name
        if spec.kind == 'double_array' and spec.min is not None:
            assert f'each element in [{spec.min:g}, {spec.max or math.inf:g}]' \
                in d.additional_constraints, name
        if spec.choices:
            assert 'one of: ' + ', '.join(spec.choices) in d.additional_constraints, name
        if spec.length:
            assert f'{spec.length} elements' in d.additional_constraints, name
    # structural: the layout, the rates the timers were built with, the simulated hardware
    for name in STRUCTURAL:
        assert described[name].read_only, name
    for name in specs:
        if f'.{PLANT_PREFIX}' in name:
            assert described[name].read_only, name


def test_node_specific_parameters_are_described(nodes, probe):
    cfg = load_config(str(CONFIG))
    driver = describe(probe, 'thruster_driver_node')
    for name in cfg.names:
        kind = driver[f'faults.{name}.kind']
        assert 'one of: none, stuck' in kind.additional_constraints
        (r,) = driver[f'faults.{name}.value'].floating_point_range
        assert (r.from_value, r.to_value) == (0.0, 1.0)
    markers = describe(probe, 'thruster_markers_node')
    assert markers['markers.rate'].read_only  # the refresh timer is built once
    assert not markers['markers.length_per_newton'].read_only
    assert '[m/N]' in markers['markers.length_per_newton'].description


def test_parameter_services_enforce_the_descriptors(nodes, probe):
    refused = set_value(probe, 'allocator_node', 'frame_id',
                        ParameterValue(type=ParameterType.PARAMETER_STRING,
                                       string_value='odom'))
    assert not refused.successful and 'read-only' in refused.reason
    refused = set_value(probe, 'thruster_driver_node',
                        f'thrusters.{load_config(str(CONFIG)).names[0]}.sim.amplifier_gain',
                        double(2.0))
    assert not refused.successful and 'read-only' in refused.reason
    refused = set_value(probe, 'allocator_node', 'command_timeout', double(100.0))
    assert not refused.successful  # outside the descriptor's 0.01..60 s
    # inside the ROS range [0, max] but not > 0: the schema names the parameter
    refused = set_value(probe, 'estimator_node', 'thrusters.surge_port.forward_slope',
                        double(0.0))
    assert not refused.successful
    assert "parameter 'thrusters.surge_port.forward_slope': must be > 0" in refused.reason
    accepted = set_value(probe, 'allocator_node', 'command_timeout', double(0.7))
    assert accepted.successful, accepted.reason
    got = call(probe, GetParameters, '/allocator_node/get_parameters',
               GetParameters.Request(names=['command_timeout']))
    assert got.values[0].double_value == 0.7
    for process in nodes.processes.values():
        assert process.proc.poll() is None, process.output()


def test_out_of_range_start_value_exits_non_zero_naming_the_parameter(ros):
    driver = NodeProcess('thruster_driver_node', params={'seed': -1})
    assert driver.wait(20) == 2, driver.output()
    assert 'seed' in driver.output() and 'Traceback' not in driver.output()
