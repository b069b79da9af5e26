"""Topic-level tests of allocator_node: the real executable as a subprocess, driven through
its topics and its parameter service like a controller and a health monitor would."""

import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from scipy.optimize import lsq_linear
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from sauvim_thrusters.allocation.allocator import make_allocator, thrust_bounds
from sauvim_thrusters.nodes.allocator_node import read_availability
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, NodeProcess, wait_until, wrench_msg, wrench_values

CFG = load_config(str(CONFIG))
NAMES = list(CFG.names)
SETTLE = 15.0  # s: generous, the machine is shared


class Allocator:
    """allocator_node in its own namespace, with the probe subscribed to its outputs."""

    def __init__(self, probe, namespace, params=None):
        self.probe = probe
        self.ns = namespace
        self.process = NodeProcess('allocator_node', namespace=namespace, params=params)
        for topic, kind in (('thrusters/cmd_thrust', JointState),
                            ('allocation/achieved_wrench', WrenchStamped),
                            ('allocation/shortfall', WrenchStamped),
                            ('allocation/saturated', Bool)):
            probe.subscribe(kind, self.topic(topic))
        probe.subscribe(DiagnosticArray, '/diagnostics')
        self.availability = probe.publisher(JointState, self.topic('thrusters/availability'),
                                            qos=10)
        self.commands = probe.publisher(WrenchStamped, self.topic('cmd_wrench'))
        assert wait_until(lambda: self.commands.get_subscription_count() > 0, SETTLE), \
            self.process.output()
        self.params = AsyncParameterClient(probe.node, f'{namespace}/allocator_node')
        assert self.params.wait_for_services(SETTLE)

    def topic(self, name):
        return f'{self.ns}/{name}'

    def command(self, wrench, duration=0.6):
        self.probe.command(wrench, duration, topic=self.topic('cmd_wrench'))

    def outputs_for(self, wrench, duration=0.6):
        """Command for a while; the last thrusts and achieved wrench after it."""
        self.command(wrench, duration)
        t0 = time.monotonic()
        self.command(wrench, 0.3)
        thrust = self.probe.wait_for(self.topic('thrusters/cmd_thrust'), since=t0)
        achieved = self.probe.wait_for(self.topic('allocation/achieved_wrench'), since=t0)
        assert thrust is not None and achieved is not None, self.process.output()
        time.sleep(0.1)
        return (np.array(self.probe.last(self.topic('thrusters/cmd_thrust')).effort),
                np.array(wrench_values(self.probe.last(self.topic('allocation/achieved_wrench')))))

    def set(self, **values):
        params = [Parameter(name.replace('__', '.'), value=value)
                  for name, value in values.items()]
        future = self.params.set_parameters(params)
        assert wait_until(future.done, SETTLE)
        results = future.result().results
        assert all(r.successful for r in results), [r.reason for r in results]

    def publish_availability(self, names, values):
        msg = JointState()
        msg.name = list(names)
        msg.effort = [float(v) for v in values]
        self.availability.publish(msg)

    def status(self, task, predicate=lambda s: True, timeout=SETTLE):
        """A diagnostic status of this node (name '<node>: <task>') matching predicate."""
        hardware_id = f'{self.ns}/allocator_node'

        def match(msg):
            return any(s.hardware_id == hardware_id and s.name == f'allocator_node: {task}'
                       and predicate(s) for s in msg.status)
        msg = self.probe.wait_for('/diagnostics', match, timeout=timeout,
                                  since=time.monotonic())
        if msg is None:
            return None
        return next(s for s in msg.status if s.hardware_id == hardware_id
                    and s.name == f'allocator_node: {task}' and predicate(s))

    def stop(self):
        assert self.process.stop() == 0, self.process.output()
        assert 'Traceback' not in self.process.output()


@pytest.fixture
def allocator(request, probe):
    a = Allocator(probe, f'/alloc_{request.node.name[5:25]}_{time.monotonic_ns() % 10**6}')
    yield a
    a.stop()


def best_achievable(cfg, wrench, capacity=None):
    """Optimal achievable wrench from scipy's bounded least squares (independent of daqp)."""
    lower, upper = thrust_bounds(cfg, capacity)
    active = upper > lower
    A = cfg.geometry.matrix[:, active]
    res = lsq_linear(A, np.asarray(wrench)[cfg.geometry.axis_index],
                     bounds=(lower[active], upper[active]), method='bvls', tol=1e-13,
                     lsmr_tol=None)
    return cfg.geometry.full[:, active] @ res.x


def test_beyond_the_limits_gives_the_optimal_achievable_wrench(allocator, probe):
    wrench = [700.0, 50.0, 0.0, 0.0, 0.0, 150.0]  # surge beyond the two 245 N thrusters
    allocator.command(wrench)
    stamp = probe.node.get_clock().now().to_msg()
    t0 = time.monotonic()
    allocator.commands.publish(wrench_msg(wrench, stamp=stamp))

    def same_stamp(m):
        return m.header.stamp == stamp
    achieved = probe.wait_for(allocator.topic('allocation/achieved_wrench'), same_stamp,
                              since=t0)
    shortfall = probe.wait_for(allocator.topic('allocation/shortfall'), same_stamp, since=t0)
    assert achieved is not None and shortfall is not None
    achieved = np.array(wrench_values(achieved))
    optimum = best_achievable(CFG, wrench)
    np.testing.assert_allclose(achieved, optimum, atol=1e-6)
    assert achieved[0] < 2 * CFG.thrusters[0].max_forward_thrust + 1e-6  # both surge at full
    np.testing.assert_allclose(wrench_values(shortfall), np.array(wrench) - achieved,
                               atol=1e-6)
    assert probe.wait_for(allocator.topic('allocation/saturated'), lambda m: m.data,
                          since=t0) is not None
    # An attainable command clears the flag and the shortfall.
    t1 = time.monotonic()
    allocator.command([100.0, 0, 0, 0, 0, 0], 0.4)
    assert probe.wait_for(allocator.topic('allocation/saturated'), lambda m: not m.data,
                          since=t1) is not None
    last = wrench_values(probe.last(allocator.topic('allocation/shortfall')))
    assert all(v == 0.0 for v in last)


def test_disabling_a_thruster_moves_its_thrust_to_the_others(allocator, probe):
    wrench = [150.0, 20.0, 120.0, 10.0, -30.0, 25.0]
    index = NAMES.index('heave_bow_port')
    before, achieved = allocator.outputs_for(wrench)
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)
    assert abs(before[index]) > 1.0
    allocator.set(thrusters__heave_bow_port__capacity=0.0)
    after, achieved = allocator.outputs_for(wrench)
    assert after[index] == 0.0
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)  # still attainable, still exact
    capacity = CFG.column('capacity')
    capacity[index] = 0.0
    np.testing.assert_allclose(after, make_allocator(CFG, capacity).allocate(
        np.array(wrench)).thrust, atol=1e-6)
    status = allocator.status('thruster availability',
                              lambda s: 'disabled: heave_bow_port' in s.message)
    assert status is not None and status.level == DiagnosticStatus.WARN


def test_availability_topic_derates_disables_and_reports_lost_dof(allocator, probe):
    wrench = [100.0, 40.0, 50.0, 0.0, 0.0, 20.0]
    sway = [NAMES.index('sway_bow'), NAMES.index('sway_stern')]
    _, achieved = allocator.outputs_for(wrench)
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)
    # Both sway thrusters fail: sway is lost, the rest is still allocated at its best.
    allocator.publish_availability(['sway_bow', 'sway_stern'], [0.0, 0.0])
    thrust, achieved = allocator.outputs_for(wrench)
    assert thrust[sway[0]] == 0.0 and thrust[sway[1]] == 0.0
    capacity = CFG.column('capacity')
    capacity[sway] = 0.0
    np.testing.assert_allclose(achieved, best_achievable(CFG, wrench, capacity), atol=1e-6)
    assert abs(achieved[1]) < 1e-9
    status = allocator.status('thruster availability', lambda s: 'lost DOF' in s.message)
    assert status is not None and status.level == DiagnosticStatus.ERROR
    assert 'sway' in dict((kv.key, kv.value) for kv in status.values)['lost_dof']
    assert 'cannot produce' in allocator.process.output()
    # A subset message: sway_stern back at half capacity, sway_bow stays failed.
    allocator.publish_availability(['sway_stern'], [0.5])
    thrust, achieved = allocator.outputs_for(wrench)
    assert thrust[sway[0]] == 0.0 and abs(thrust[sway[1]]) > 1.0
    assert thrust[sway[1]] <= 0.5 * CFG.thrusters[sway[1]].max_forward_thrust + 1e-9
    # Bad messages are rejected and change nothing.
    allocator.publish_availability(['sway_bow'], [1.5])
    allocator.publish_availability(['no_such_thruster'], [1.0])
    allocator.publish_availability(['sway_bow', 'sway_stern'], [1.0])
    again, _ = allocator.outputs_for(wrench)
    np.testing.assert_allclose(again, thrust, atol=1e-9)
    assert wait_until(lambda: 'rejected thrusters/availability' in allocator.process.output(),
                      5.0)
    # Ignoring the topic restores the parameter capacities.
    allocator.set(allocation__use_availability=False)
    thrust, achieved = allocator.outputs_for(wrench)
    assert abs(thrust[sway[0]]) > 1.0
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)


def test_center_of_mass_change_changes_the_thrusts_as_the_new_tcm_says(allocator, probe):
    wrench = [200.0, 0.0, 100.0, 0.0, 0.0, 0.0]
    before, _ = allocator.outputs_for(wrench)
    new_com = [0.4, 0.05, 0.3]
    moved = CFG.with_values({'center_of_mass': new_com})
    sent = []
    stop = threading.Event()

    def keep_commanding():
        while not stop.is_set():
            stamp = probe.node.get_clock().now().to_msg()
            sent.append(stamp)
            allocator.commands.publish(wrench_msg(wrench, stamp=stamp))
            time.sleep(0.02)
    t0 = time.monotonic()
    commander = threading.Thread(target=keep_commanding)
    commander.start()
    try:
        time.sleep(0.3)
        allocator.set(center_of_mass=new_com)
        time.sleep(0.5)
    finally:
        stop.set()
        commander.join()
    time.sleep(0.3)
    # Every command sent across the rebuild was answered.
    answered = {(m.header.stamp.sec, m.header.stamp.nanosec)
                for m in probe.since(allocator.topic('allocation/achieved_wrench'), t0)}
    assert len(sent) > 20
    assert all((s.sec, s.nanosec) in answered for s in sent), (len(sent), len(answered))
    after, achieved = allocator.outputs_for(wrench)
    expected = make_allocator(moved).allocate(np.array(wrench))
    np.testing.assert_allclose(after, expected.thrust, atol=1e-6)
    np.testing.assert_allclose(moved.geometry.full @ after, wrench, atol=1e-6)
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)
    assert np.max(np.abs(after - before)) > 1.0


def test_read_availability_rejects_bad_messages():
    index = {n: i for i, n in enumerate(NAMES)}

    def msg(names, values):
        m = JointState()
        m.name = names
        m.effort = values
        return m
    assert read_availability(msg(['sway_bow'], [0.5]), index) == ([2], [0.5])
    assert 'not within 0..1' in read_availability(msg(['sway_bow'], [-0.1]), index)
    assert 'not within 0..1' in read_availability(msg(['sway_bow'], [float('nan')]), index)
    assert 'unknown' in read_availability(msg(['x'], [1.0]), index)
    assert 'duplicated' in read_availability(msg(['sway_bow', 'sway_bow'], [1.0, 1.0]), index)
    assert 'effort values' in read_availability(msg(['sway_bow'], []), index)
    assert 'no thruster names' in read_availability(msg([], []), index)
