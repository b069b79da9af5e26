"""Robustness at topic level: fuzzed topics and parameters, watchdogs, restarts, config files.

Every node must keep running, publish nothing non-finite, reject each bad input with a
counter on /diagnostics, and keep handling the good inputs interleaved with the bad ones.
"""

import math
import random
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import JointState

from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, NodeProcess, Pipeline, wait_until, wrench_msg, wrench_values

CFG = load_config(str(CONFIG))
NAMES = list(CFG.names)
OUTPUTS = {
    'allocator_node': [(JointState, 'thrusters/cmd_voltage'), (JointState, 'thrusters/cmd_thrust'),
                       (WrenchStamped, 'allocation/achieved_wrench')],
    'thruster_driver_node': [(JointState, 'thrusters/shaft_speed'),
                             (JointState, 'thrusters/true_thrust'),
                             (JointState, 'thrusters/motor_current')],
    'estimator_node': [(WrenchStamped, 'estimated_wrench'),
                       (JointState, 'thrusters/estimated_thrust')],
}
BAD_VALUES = [float('nan'), float('inf'), -float('inf'), 1e300, -1e12, 5e-324]


def all_numbers(msg) -> list[float]:
    if isinstance(msg, WrenchStamped):
        return wrench_values(msg)
    return list(msg.position) + list(msg.velocity) + list(msg.effort)


def stamp(sec: int) -> Time:
    return Time(sec=sec, nanosec=0)


def bad_wrenches(rng: random.Random, now_sec: int):
    """Malformed and adversarial cmd_wrench messages."""
    while True:
        kind = rng.randrange(5)
        values = [rng.uniform(-100, 100) for _ in range(6)]
        if kind == 0:
            values[rng.randrange(6)] = rng.choice(BAD_VALUES[:5])
            yield wrench_msg(values, stamp=stamp(now_sec))
        elif kind == 1:
            yield wrench_msg(values, frame_id=rng.choice(['odom', 'map', 'BASE_LINK', ' ']))
        elif kind == 2:  # far-future / past / out-of-order stamps with non-finite data
            values[0] = float('nan')
            yield wrench_msg(values, stamp=stamp(rng.choice([0, 1, now_sec + 10**6, 2**31 - 1])))
        elif kind == 3:
            values[rng.randrange(6)] = rng.choice([1e7, -1e9, 1e308])
            yield wrench_msg(values)
        else:
            yield wrench_msg([float('nan')] * 6, frame_id='odom')


def bad_joint_states(rng: random.Random, field: str):
    """Malformed JointStates: wrong names, lengths and values."""
    while True:
        kind = rng.randrange(7)
        msg = JointState()
        names = list(NAMES)
        values = [rng.uniform(-5, 5) for _ in names]
        if kind == 0:
            names[rng.randrange(len(names))] = 'no_such_thruster'
        elif kind == 1:
            names[1] = names[0]  # duplicated
        elif kind == 2:
            del names[rng.randrange(len(names))]  # missing
            del values[0]
        elif kind == 3:
            values = values[:-1]  # length mismatch
        elif kind == 4:
            names, values = [], []  # empty
        elif kind == 5:
            names = names * 50  # oversized
            values = values * 50
        else:
            values[rng.randrange(len(values))] = rng.choice(BAD_VALUES[:5])
        msg.name = names
        setattr(msg, field, values)
        yield msg


def good_joint_state(field: str, value: float) -> JointState:
    msg = JointState()
    msg.name = NAMES
    setattr(msg, field, [value] * len(NAMES))
    return msg


def rejected_count(probe, node_name: str) -> int:
    """The node's rejected_messages counter from its latest /diagnostics status."""
    for arr in reversed(probe.all('/diagnostics')):
        for status in arr.status:
            if status.name.startswith(node_name + ':'):
                for kv in status.values:
                    if kv.key == 'rejected_messages':
                        return int(kv.value)
    return -1


def subscribe_outputs(probe, node_name):
    for msg_type, topic in OUTPUTS[node_name]:
        probe.subscribe(msg_type, topic, qos=1000)  # the probe must not be what drops
    probe.subscribe(DiagnosticArray, '/diagnostics')


def assert_all_outputs_finite(probe, node_name):
    count = 0
    for _, topic in OUTPUTS[node_name]:
        for msg in probe.all(topic):
            numbers = all_numbers(msg)
            assert all(math.isfinite(v) for v in numbers), (topic, numbers)
            count += 1
    return count


FUZZ_COUNT = 1200


GROUP = 5  # fits the nodes' 10-deep command queues: paced groups reach the node whole


def fuzz(pub, bad, good, count, pace=0.012):
    """Send ``count`` bad messages in paced groups, each group ending with a good one; then an
    unpaced burst far above any nominal rate. Returns (bad sent paced, good sent)."""
    good_sent = 0
    for _ in range(0, count, GROUP - 1):
        for _ in range(GROUP - 1):
            pub.publish(next(bad))
        pub.publish(good())
        good_sent += 1
        time.sleep(pace)
    paced = good_sent * (GROUP - 1)
    for _ in range(500):
        pub.publish(next(bad))
    time.sleep(0.3)
    pub.publish(good())
    return paced, good_sent


def test_allocator_survives_fuzzed_wrenches_and_keeps_serving_good_ones(ros, probe):
    rng = random.Random(7)
    with Pipeline(nodes=('allocator_node',)) as p:
        subscribe_outputs(probe, 'allocator_node')
        pub = probe.publisher(WrenchStamped, 'cmd_wrench', qos=100)
        assert wait_until(lambda: pub.get_subscription_count() > 0, 20)
        time.sleep(0.5)
        bad = bad_wrenches(rng, probe.node.get_clock().now().to_msg().sec)
        counter = iter(range(10**9))

        def good():
            return wrench_msg([40.0 + next(counter) % 7, 0, 0, 0, 0, 0],
                              stamp=probe.node.get_clock().now().to_msg())
        paced, good_sent = fuzz(pub, bad, good, FUZZ_COUNT)
        time.sleep(1.0)
        assert p['allocator_node'].proc.poll() is None, p['allocator_node'].output()
        assert assert_all_outputs_finite(probe, 'allocator_node') > 0
        served = [m for m in probe.all('allocation/achieved_wrench')
                  if 39.0 < m.wrench.force.x < 48.0]
        assert len(served) >= 0.9 * good_sent  # good commands keep being served
        assert wait_until(lambda: rejected_count(probe, 'allocator_node') >= 0.9 * paced, 5), (
            rejected_count(probe, 'allocator_node'), paced)
        assert 'rejected cmd_wrench' in p['allocator_node'].output()


@pytest.mark.parametrize('node_name, topic, field, good_value', [
    ('thruster_driver_node', 'thrusters/cmd_voltage', 'effort', 2.0),
    ('estimator_node', 'thrusters/shaft_speed', 'velocity', 30.0),
])
def test_joint_state_inputs_survive_fuzzing(ros, probe, node_name, topic, field, good_value):
    rng = random.Random(11)
    with Pipeline(nodes=(node_name,)) as p:
        subscribe_outputs(probe, node_name)
        pub = probe.publisher(JointState, topic, qos=100)
        assert wait_until(lambda: pub.get_subscription_count() > 0, 20)
        time.sleep(0.5)
        bad = bad_joint_states(rng, field)
        t_start = time.monotonic()
        paced, good_sent = fuzz(pub, bad, lambda: good_joint_state(field, good_value),
                                FUZZ_COUNT)
        time.sleep(1.0)
        assert p[node_name].proc.poll() is None, p[node_name].output()
        assert assert_all_outputs_finite(probe, node_name) > 0
        assert wait_until(lambda: rejected_count(probe, node_name) >= 0.9 * paced, 5), (
            rejected_count(probe, node_name), paced)
        # good input kept being handled: one estimate per good speed message (the values are
        # the fault detector's business: speeds without any command look like a sensor fault)
        if node_name == 'estimator_node':
            assert len(probe.all('estimated_wrench')) >= 0.9 * good_sent
        else:  # the good voltages spun every rotor up (the watchdog stops them again after)
            assert probe.wait_for('thrusters/shaft_speed', lambda m: all(v > 0 for v in
                                                                         m.velocity),
                                  5, since=t_start) is not None


def _param(name, value) -> ParameterMsg:
    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    elif value and all(isinstance(x, str) for x in value):
        v.type, v.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, list(value)
    else:
        v.type, v.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(x)
                                                                             for x in value]
    return ParameterMsg(name=name, value=v)


def call(probe, srv_type, name, request, timeout=10.0):
    client = probe.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout)
    future = client.call_async(request)
    assert wait_until(future.done, timeout)
    probe.node.destroy_client(client)
    return future.result()


def bad_parameter_sets(rng: random.Random):
    """Wrong types, out-of-range and inconsistent values."""
    t = rng.choice(NAMES)
    return rng.choice([
        [('center_of_mass', 'forward')],
        [('center_of_mass', [1.0, 2.0])],
        [('center_of_mass', [float('nan'), 0.0, 0.0])],
        [('command_timeout', -1.0)],
        [('command_timeout', 'soon')],
        [('command_timeout', float('inf'))],
        [(f'thrusters.{t}.forward_slope', 0.0)],
        [(f'thrusters.{t}.forward_slope', -rng.uniform(0.1, 100))],
        [(f'thrusters.{t}.direction', [0.0, 0.0, 0.0])],
        [(f'thrusters.{t}.direction', [rng.uniform(2, 5), 0.0, 0.0])],
        [(f'thrusters.{t}.max_forward_thrust', 1e6)],  # beyond 10 V with this slope
        [(f'thrusters.{t}.capacity', 1.5)],
        [(f'thrusters.{t}.position', [0.0, 0.0, 0.0]), (f'thrusters.{t}.direction', [1.0])],
        [('allocation.objective', 'fastest')],
        [('allocation.axis_weights', [1.0, 1.0])],
        [('frame_id', 'odom')],  # read-only
        [('thruster_names', ['a', 'b'])],  # read-only
    ])


def test_fuzzed_parameters_are_rejected_with_a_reason_and_change_nothing(ros, probe):
    rng = random.Random(3)
    with Pipeline(nodes=('allocator_node',)):
        probe.subscribe(JointState, 'thrusters/cmd_thrust')
        pub = probe.publisher(WrenchStamped, 'cmd_wrench')
        assert wait_until(lambda: pub.get_subscription_count() > 0, 20)
        command = [120.0, -20.0, 40.0, 5.0, -10.0, 15.0]

        def thrusts_for_command():
            t0 = time.monotonic()
            pub.publish(wrench_msg(command, stamp=probe.node.get_clock().now().to_msg()))
            msg = probe.wait_for('thrusters/cmd_thrust',
                                 lambda m: any(abs(v) > 1e-9 for v in m.effort), 5, since=t0)
            return np.array(msg.effort)

        before = thrusts_for_command()
        tried = 0
        for _ in range(150):
            changes = bad_parameter_sets(rng)
            # atomically: an inconsistent pair must be refused as a whole
            request = SetParametersAtomically.Request(
                parameters=[_param(n, v) for n, v in changes])
            result = call(probe, SetParametersAtomically,
                          '/allocator_node/set_parameters_atomically', request).result
            assert not result.successful, changes
            assert result.reason, changes
            tried += 1
        np.testing.assert_allclose(thrusts_for_command(), before, atol=1e-9)
        # a valid change still applies
        ok = call(probe, SetParameters, '/allocator_node/set_parameters', SetParameters.Request(
            parameters=[_param('center_of_mass', [0.4, 0.0, 0.1])])).results
        assert ok[0].successful, ok[0].reason
        assert not np.allclose(thrusts_for_command(), before, atol=1e-3)
        got = call(probe, GetParameters, '/allocator_node/get_parameters',
                   GetParameters.Request(names=['center_of_mass'])).values
        assert list(got[0].double_array_value) == [0.4, 0.0, 0.1]
        assert tried == 150


def test_allocator_watchdog_zeroes_voltages_even_after_a_far_future_stamp(ros, probe):
    with Pipeline(nodes=('allocator_node',), params={'command_timeout': 0.3}):
        probe.subscribe(JointState, 'thrusters/cmd_voltage')
        pub = probe.publisher(WrenchStamped, 'cmd_wrench')
        assert wait_until(lambda: pub.get_subscription_count() > 0, 20)
        future = stamp(probe.node.get_clock().now().to_msg().sec + 3600)
        for _ in range(10):
            pub.publish(wrench_msg([150.0, 0, 0, 0, 0, 0], stamp=future))
            time.sleep(0.02)
        assert probe.wait_for('thrusters/cmd_voltage', lambda m: any(m.effort), 5)
        t_stop = time.monotonic()
        zero = probe.wait_for('thrusters/cmd_voltage', lambda m: not any(m.effort), 5,
                              since=t_stop)
        assert zero is not None
        # within command_timeout plus one watchdog period and scheduling slack
        first_zero = min(ts for ts, m in probe.messages['thrusters/cmd_voltage']
                         if ts >= t_stop and not any(m.effort))
        assert first_zero - t_stop <= 0.3 + 0.1 + 0.3


def test_estimator_marks_its_wrench_stale_when_speeds_stop(ros, probe):
    with Pipeline(nodes=('estimator_node',)):
        probe.subscribe(DiagnosticArray, '/diagnostics')
        probe.subscribe(WrenchStamped, 'estimated_wrench')
        pub = probe.publisher(JointState, 'thrusters/shaft_speed')
        assert wait_until(lambda: pub.get_subscription_count() > 0, 20)

        def estimate_status():
            for arr in reversed(probe.all('/diagnostics')):
                for s in arr.status:
                    if s.name == 'estimator_node: wrench estimate':
                        return s
            return None

        end = time.monotonic() + 2.5
        while time.monotonic() < end:
            msg = good_joint_state('velocity', 20.0)
            msg.header.stamp = probe.node.get_clock().now().to_msg()
            pub.publish(msg)
            time.sleep(0.01)
        assert wait_until(lambda: estimate_status() is not None and
                          estimate_status().level == b'\x00', 3)
        t_stop = time.monotonic()
        assert wait_until(lambda: estimate_status().level != b'\x00' and
                          'stale' in estimate_status().message, 4)
        time.sleep(0.5)
        # and nothing was published as a fresh estimate after the speeds stopped
        assert all(ts < t_stop + 0.05 for ts, _ in probe.messages['estimated_wrench'])


@pytest.mark.parametrize('victim', ['allocator_node', 'thruster_driver_node', 'estimator_node'])
def test_pipeline_recovers_after_a_node_is_killed_and_restarted(ros, probe, victim):
    command = [150.0, 0.0, 60.0, 0.0, 0.0, 20.0]
    tolerance = 0.03 * np.linalg.norm(command) + 2.0

    def estimate_follows():
        msg = probe.last('estimated_wrench')
        return msg is not None and np.all(np.abs(np.array(wrench_values(msg)) - command)
                                          <= tolerance)

    with Pipeline() as p:
        probe.subscribe(WrenchStamped, 'estimated_wrench')
        assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0, 20)
        probe.command(command, duration=3.0)
        assert estimate_follows()
        p[victim].proc.kill()
        p[victim].proc.wait()
        p.processes[victim] = NodeProcess(victim)  # restarted, nothing else touched
        deadline = time.monotonic() + 20
        recovered = False
        while time.monotonic() < deadline and not recovered:
            probe.command(command, duration=0.5)
            recovered = estimate_follows()
        assert recovered, p[victim].output()
        for name in p.processes:
            assert p[name].proc.poll() is None, (name, p[name].output())


def test_a_typo_beside_the_key_it_misspells_is_named_and_the_nodes_run(ros, tmp_path):
    """A typo beside the key it misspells leaves that key's value in force: the allocator,
    which uses command_timeout, names the typo and the key set too; the estimator uses
    neither command_timeout nor the driver's sim block and says so. Both run. (A typo of a
    key a node needs, alone, stops that node: test_config_cases.py.)"""
    text = CONFIG.read_text().replace('    command_timeout: 0.5\n',
                                      '    command_timeout: 0.5\n    comand_timeout: 2.0\n', 1)
    text = text.replace('          gear_ratio: 20.0\n',
                        '          gear_rato: 20.0\n          gear_ratio: 20.0\n', 1)
    assert 'gear_rato' in text and 'comand_timeout' in text
    path = tmp_path / 'typos.yaml'
    path.write_text(text)
    allocator = NodeProcess('allocator_node', params_file=path, log_dir=tmp_path)
    estimator = NodeProcess('estimator_node', params_file=path, log_dir=tmp_path)
    try:
        assert wait_until(lambda: 'ready:' in allocator.output(), 20), allocator.output()
        assert "unknown parameter 'comand_timeout'; did you mean 'command_timeout'? " \
               '(ignored: command_timeout is set too)' in allocator.output()
        assert wait_until(lambda: 'gear_rato' in estimator.output(), 15), estimator.output()
        out = estimator.output()
        assert "unknown parameter 'comand_timeout'; did you mean 'command_timeout'? " \
               '(ignored: estimator_node does not use it)' in out, out
        assert "did you mean 'thrusters.surge_port.sim.gear_ratio'? (ignored" in out, out
        assert allocator.proc.poll() is None and estimator.proc.poll() is None
    finally:
        assert allocator.stop() == 0
        assert estimator.stop() == 0
