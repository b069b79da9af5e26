"""Topic-level: the nodes take the thruster geometry from the robot_description topic
(geometry.source robot_description), published latched by another process before or after
they start; a new description rebuilds the allocation, a broken one is rejected with the
reason while the old geometry stays; the allocator's allocation/wrench_limits follow the
geometry, the capacities and the supply."""

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from sauvim_thrusters.allocation.allocator import thrust_bounds
from sauvim_thrusters.allocation.wrench_limits import WrenchLimits
from sauvim_thrusters.models.thruster_model import ThrusterModels
from sauvim_thrusters.ros.qos import LATCHED_QOS
from sauvim_thrusters.vehicle.config import SystemConfig, load_config
from sauvim_thrusters.vehicle.description import load_description
from sauvim_thrusters.vehicle.params_file import read_params_file
from support import (CONFIG, REAL_DESCRIPTION, ROOT, NodeProcess, linprog_limits,
                     real_bluerov2_params, wait_until, wrench_values)

PARAMS = ROOT / 'config' / 'bluerov2_heavy_description.yaml'
XACRO = ROOT / 'config' / 'bluerov2_heavy.urdf.xacro'
ORIGINAL = load_description(str(XACRO))
# the vertical thrusters moved outward: more roll and pitch
WIDER = ORIGINAL.replace('0.12 0.218 0.0', '0.2 0.3 0.0').replace(
    '0.12 -0.218 0.0', '0.2 -0.3 0.0').replace('-0.12 0.218 0.0', '-0.2 0.3 0.0').replace(
    '-0.12 -0.218 0.0', '-0.2 -0.3 0.0')
BROKEN = WIDER.replace('<joint name="rear_stbd"', '<joint name="rear_stbd_moved"')
SETTLE = 20.0


def config_of(text):
    return SystemConfig.from_parameters(read_params_file(str(PARAMS), 'allocator_node'), text)


def expected_limits(cfg, capacity=None, supply=None):
    """allocation/wrench_limits as an independent LP solve gives them."""
    lower, upper = thrust_bounds(cfg, capacity)
    if supply is not None:
        models = ThrusterModels.from_config(cfg)
        models.set_supply_voltage(np.full(len(cfg.names), supply))
        reverse, forward = models.thrust_limits()
        cap = np.ones(len(cfg.names)) if capacity is None else capacity
        lower, upper = -reverse * cap, forward * cap
    return WrenchLimits(*linprog_limits(cfg, lower, upper))


class Vehicle:
    """The probe's side: the description publisher and the allocator's topics."""

    def __init__(self, probe, ns):
        self.probe, self.ns = probe, ns
        self.description = probe.publisher(String, f'{ns}/robot_description', LATCHED_QOS)
        for key in ('max', 'min'):
            probe.subscribe(WrenchStamped, f'{ns}/allocation/wrench_limits/{key}',
                            qos=LATCHED_QOS)
        probe.subscribe(JointState, f'{ns}/thrusters/cmd_thrust')
        probe.subscribe(DiagnosticArray, '/diagnostics')
        self.commands = probe.publisher(WrenchStamped, f'{ns}/cmd_wrench')

    def publish(self, text):
        self.description.publish(String(data=text))

    def limits(self, expected, since):
        """The max and min limits, once both equal ``expected`` (1e-6 relative)."""
        def equal(key, values):
            def check(msg):
                return np.allclose(wrench_values(msg), values, rtol=1e-6, atol=1e-9)
            return self.probe.wait_for(f'{self.ns}/allocation/wrench_limits/{key}', check,
                                       timeout=SETTLE, since=since)
        return (equal('max', expected.maximum) is not None
                and equal('min', expected.minimum) is not None)

    def thrust_for(self, wrench, frame_id='base_link'):
        """The thrusts of a command held for a while (not the watchdog's zeros before it)."""
        topic = f'{self.ns}/cmd_wrench'
        self.probe.command(wrench, 0.4, topic=topic, frame_id=frame_id)
        t0 = time.monotonic()
        self.probe.command(wrench, 0.2, topic=topic, frame_id=frame_id)
        msg = self.probe.wait_for(f'{self.ns}/thrusters/cmd_thrust', since=t0)
        assert msg is not None
        return np.array(msg.effort)

    def status(self, predicate, since):
        def match(msg):
            return any(s.hardware_id == f'{self.ns}/allocator_node'
                       and s.name == 'allocator_node: robot description' and predicate(s)
                       for s in msg.status)
        return self.probe.wait_for('/diagnostics', match, timeout=SETTLE, since=since)


def values_of(status_msg, ns):
    (s,) = [s for s in status_msg.status if s.hardware_id == f'{ns}/allocator_node'
            and s.name == 'allocator_node: robot description']
    return {kv.key: kv.value for kv in s.values}


def test_published_before_start_then_replaced_then_broken(probe):
    ns = f'/rd_a_{time.monotonic_ns() % 10**6}'
    vehicle = Vehicle(probe, ns)
    vehicle.publish(ORIGINAL)  # once, latched, before the node exists
    node = NodeProcess('allocator_node', params_file=PARAMS, namespace=ns)
    try:
        original, wider = config_of(ORIGINAL), config_of(WIDER)
        t0 = time.monotonic()
        assert vehicle.limits(expected_limits(original), t0), node.output()
        roll = [0.0, 0.0, 0.0, 25.0, 0.0, 0.0]
        thrust = vehicle.thrust_for(roll)
        np.testing.assert_allclose(original.geometry.full @ thrust, roll, atol=1e-6)
        # a new description at runtime: the next command is allocated on it
        t1 = time.monotonic()
        vehicle.publish(WIDER)
        assert vehicle.limits(expected_limits(wider), t1), node.output()
        thrust = vehicle.thrust_for(roll)
        np.testing.assert_allclose(wider.geometry.full @ thrust, roll, atol=1e-6)
        assert not np.allclose(original.geometry.full @ thrust, roll, atol=1e-3)
        # a broken one: rejected with the reason, the wider geometry stays
        t2 = time.monotonic()
        vehicle.publish(BROKEN)
        msg = vehicle.status(lambda s: any(kv.key == 'descriptions_rejected' and kv.value == '1'
                                           for kv in s.values), t2)
        assert msg is not None, node.output()
        values = values_of(msg, ns)
        assert values['descriptions_applied'] == '2'
        assert ("thruster 'rear_stbd': no joint 'rear_stbd' in the description; its joints: "
                in values['last_rejection'])
        assert wait_until(lambda: 'rejected robot_description' in node.output(), 5.0)
        assert 'no joint' in node.output()
        thrust = vehicle.thrust_for(roll)
        np.testing.assert_allclose(wider.geometry.full @ thrust, roll, atol=1e-6)
        # malformed XML too
        vehicle.publish(WIDER[:300])
        assert vehicle.status(lambda s: any(kv.key == 'descriptions_rejected' and kv.value == '2'
                                            for kv in s.values), t2) is not None
        assert 'robot_description topic: line' in node.output()
        assert 'malformed XML' in node.output()
    finally:
        assert node.stop() == 0, node.output()
    assert 'Traceback' not in node.output()


def test_published_after_start_and_limits_follow_capacity_and_supply(probe):
    ns = f'/rd_b_{time.monotonic_ns() % 10**6}'
    vehicle = Vehicle(probe, ns)
    node = NodeProcess('allocator_node', params_file=PARAMS, namespace=ns)
    markers = NodeProcess('thruster_markers_node', params_file=PARAMS, namespace=ns)
    probe.subscribe(MarkerArray, f'{ns}/thrusters/markers')
    try:
        assert wait_until(lambda: 'waiting for a description' in node.output(), SETTLE), \
            node.output()
        vehicle.publish(BROKEN)  # refused: the node keeps waiting
        assert wait_until(lambda: 'rejected robot_description' in node.output(), SETTLE)
        time.sleep(1.0)
        assert 'ready:' not in node.output()
        assert node.output().count('rejected robot_description') == 1
        t0 = time.monotonic()
        vehicle.publish(WIDER)  # the nodes were up first
        cfg = config_of(WIDER)
        assert vehicle.limits(expected_limits(cfg), t0), node.output()
        # the markers draw the description's geometry
        def spheres_at_the_thrusters(msg):
            spheres = [m for m in msg.markers if m.ns == 'thrusters']
            return len(spheres) == 8 and all(
                np.allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z],
                            t.position, atol=1e-9) for m, t in zip(spheres, cfg.thrusters))
        assert probe.wait_for(f'{ns}/thrusters/markers', spheres_at_the_thrusters,
                              timeout=SETTLE, since=t0) is not None, markers.output()
        # a thruster failed (availability), then a low battery
        availability = probe.publisher(JointState, f'{ns}/thrusters/availability', qos=10)
        assert wait_until(lambda: availability.get_subscription_count() > 0, SETTLE)
        capacity = np.r_[1.0, 0.0, np.ones(6)]
        t1 = time.monotonic()
        availability.publish(JointState(name=list(cfg.names), effort=capacity.tolist()))
        assert vehicle.limits(expected_limits(cfg, capacity), t1), node.output()
        battery = probe.publisher(BatteryState, f'{ns}/battery_state', qos=10)
        assert wait_until(lambda: battery.get_subscription_count() > 0, SETTLE)
        t2 = time.monotonic()
        end = t2 + 1.0
        while time.monotonic() < end:  # fresh readings while the check runs
            battery.publish(BatteryState(voltage=13.0))
            time.sleep(0.05)
        assert vehicle.limits(expected_limits(cfg, capacity, 13.0), t2), node.output()
    finally:
        assert markers.stop() == 0, markers.output()
        assert node.stop() == 0, node.output()
    assert 'Traceback' not in node.output() + markers.output()


def test_the_parameter_until_the_topic_outranks_it(probe, tmp_path):
    import yaml
    ns = f'/rd_f_{time.monotonic_ns() % 10**6}'
    params = read_params_file(str(PARAMS), 'allocator_node')
    params['robot_description'] = WIDER
    params_file = tmp_path / 'with_description.yaml'
    params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}))
    vehicle = Vehicle(probe, ns)
    node = NodeProcess('allocator_node', params_file=params_file, namespace=ns)
    try:
        t0 = time.monotonic()
        assert vehicle.limits(expected_limits(config_of(WIDER)), t0), node.output()
        t1 = time.monotonic()
        vehicle.publish(ORIGINAL)
        assert vehicle.limits(expected_limits(config_of(ORIGINAL)), t1), node.output()
        msg = vehicle.status(lambda s: any(kv.key == 'source' and kv.value.endswith('topic')
                                           for kv in s.values), t1)
        assert msg is not None
    finally:
        assert node.stop() == 0, node.output()


def test_the_pipeline_on_the_description_publisher(probe, tmp_path):
    """The launch file's set-up: robot_description_publisher and the nodes on the description
    config; the estimated wrench follows the command through the description's geometry."""
    ns = f'/rd_c_{time.monotonic_ns() % 10**6}'
    probe.subscribe(String, f'{ns}/robot_description', qos=LATCHED_QOS)
    probe.subscribe(WrenchStamped, f'{ns}/estimated_wrench')
    nodes = [NodeProcess(name, params_file=PARAMS, namespace=ns,
                         params={'battery.fixed_voltage': 16.0}
                         if name == 'thruster_driver_node' else None)
             for name in ('allocator_node', 'thruster_driver_node', 'estimator_node')]
    publisher = NodeProcess('robot_description_publisher', params_file=None, namespace=ns,
                            params={'description_file': str(XACRO)})
    try:
        msg = probe.wait_for(f'{ns}/robot_description', timeout=SETTLE)
        assert msg is not None, publisher.output()
        assert msg.data == ORIGINAL
        for node in nodes:
            assert wait_until(lambda: 'ready:' in node.output(), SETTLE), node.output()
        wrench = [40.0, 0.0, 30.0, 0.0, 0.0, 5.0]
        probe.command(wrench, 1.5, topic=f'{ns}/cmd_wrench')
        t0 = time.monotonic()
        probe.command(wrench, 0.3, topic=f'{ns}/cmd_wrench')
        estimate = probe.wait_for(f'{ns}/estimated_wrench', since=t0)
        assert estimate is not None, nodes[2].output()
        np.testing.assert_allclose(wrench_values(estimate), wrench, atol=3.0)
    finally:
        for node in [publisher] + nodes:
            assert node.stop() == 0, node.output()


def test_the_publisher_refuses_a_malformed_file(tmp_path):
    ns = f'/rd_e_{time.monotonic_ns() % 10**6}'
    bad = tmp_path / 'bad.urdf'
    bad.write_text('<robot name="x">\n<link name="a">\n</robot>\n')
    broken = NodeProcess('robot_description_publisher', params_file=None, namespace=ns,
                         params={'description_file': str(bad)})
    assert broken.wait(SETTLE) == 2
    assert f'{bad}: line 3, column' in broken.output()


@pytest.mark.skipif(not REAL_DESCRIPTION.exists(), reason='shared/urdf not found (SAUVIM_SHARED)')
def test_the_real_description_on_the_topic(probe, tmp_path):
    import yaml
    ns = f'/rd_d_{time.monotonic_ns() % 10**6}'
    params_file = tmp_path / 'real.yaml'
    params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': real_bluerov2_params()}}))
    text = load_description(str(REAL_DESCRIPTION))
    cfg = SystemConfig.from_parameters(
        real_bluerov2_params(**{'geometry.urdf_file': str(REAL_DESCRIPTION)}))
    vehicle = Vehicle(probe, ns)
    node = NodeProcess('allocator_node', params_file=params_file, namespace=ns)
    try:
        t0 = time.monotonic()
        vehicle.publish(text)
        assert vehicle.limits(expected_limits(cfg), t0), node.output()
        wrench = [20.0, -10.0, 15.0, 2.0, 0.0, 3.0]
        thrust = vehicle.thrust_for(wrench, 'bluerov2/base_link')
        np.testing.assert_allclose(cfg.geometry.full[cfg.geometry.axis_index] @ thrust,
                                   np.array(wrench)[cfg.geometry.axis_index], atol=1e-6)
    finally:
        assert node.stop() == 0, node.output()


def test_the_launch_file_publishes_the_description_and_starts_the_nodes():
    pytest.importorskip('launch_ros', reason='launch_ros is not installed (no ros2 launch)')
    import importlib.util
    path = ROOT / 'launch' / 'bluerov2_heavy_description.launch.py'
    spec = importlib.util.spec_from_file_location('bluerov2_heavy_description_launch', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    executables = [getattr(e, 'node_executable', None)
                   for e in module.generate_launch_description().entities]
    assert {'allocator_node', 'thruster_driver_node', 'estimator_node',
            'thruster_markers_node'} <= set(executables)
    assert {'robot_state_publisher', 'robot_description_publisher'} & set(executables)


def test_sauvim_limits_with_a_thruster_failed(probe):
    ns = f'/rd_g_{time.monotonic_ns() % 10**6}'
    cfg = load_config(str(CONFIG))
    vehicle = Vehicle(probe, ns)
    node = NodeProcess('allocator_node', namespace=ns)  # geometry from the parameters
    try:
        t0 = time.monotonic()
        assert vehicle.limits(expected_limits(cfg), t0), node.output()
        availability = probe.publisher(JointState, f'{ns}/thrusters/availability', qos=10)
        assert wait_until(lambda: availability.get_subscription_count() > 0, SETTLE)
        t1 = time.monotonic()
        availability.publish(JointState(name=['sway_bow'], effort=[0.0]))
        capacity = np.array([0.0 if n == 'sway_bow' else 1.0 for n in cfg.names])
        assert vehicle.limits(expected_limits(cfg, capacity), t1), node.output()
    finally:
        assert node.stop() == 0, node.output()
