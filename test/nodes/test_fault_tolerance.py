"""Topic level: faults injected in the driver are detected by the estimator, the allocator
moves the load off the faulty thruster, and the estimated wrench comes back.

The three node executables run as subprocesses; faults are set through the driver's
``faults.<name>.kind`` / ``.value`` parameters. Latencies are measured on message stamps
(driver readings and estimator diagnostics share the wall clock), not on test timing.
"""

import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.nodes.estimator_node import AVAILABILITY_PERIOD
from support import CONFIG, Pipeline, wait_until, wrench_msg, wrench_values

CFG = load_config(str(CONFIG), 'estimator_node')
NAMES = list(CFG.names)
HEAVE_PITCH = [0.0, 0.0, 100.0, 0.0, 40.0, 0.0]  # attainable without any one vertical
AVAILABILITY_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def thruster_status(msg: DiagnosticArray, name: str):
    for status in msg.status:
        if status.name == f'estimator_node: thruster {name}':
            return status
    return None


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def decision(msg: DiagnosticArray, name: str):
    """The estimator's decision on thruster ``name`` (None: another node's diagnostics)."""
    status = thruster_status(msg, name)
    return None if status is None else values(status)['decision']


def estimator_diagnostics(probe, since):
    return [m for m in probe.since('/diagnostics', since)
            if thruster_status(m, NAMES[0]) is not None]


class Commander:
    """Publishes a (changeable) wrench at 50 Hz from a thread, stamped now."""

    def __init__(self, probe, wrench):
        self.probe = probe
        self.wrench = list(wrench)
        self._pub = probe.publisher(WrenchStamped, 'cmd_wrench')
        self._running = True
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while self._running:
            self._pub.publish(wrench_msg(self.wrench, 'base_link',
                                         self.probe.node.get_clock().now().to_msg()))
            time.sleep(0.02)

    def stop(self):
        self._running = False
        self._thread.join(2.0)


def set_fault(probe, name, kind, value=1.0):
    client = AsyncParameterClient(probe.node, 'thruster_driver_node')
    assert client.wait_for_services(timeout_sec=15.0)
    future = client.set_parameters([Parameter(f'faults.{name}.kind', value=kind),
                                    Parameter(f'faults.{name}.value', value=float(value))])
    assert wait_until(future.done, 10.0)
    assert all(r.successful for r in future.result().results), future.result()


def start(probe, wrench, settle=3.0):
    probe.subscribe(DiagnosticArray, '/diagnostics')
    probe.subscribe(WrenchStamped, 'estimated_wrench')
    probe.subscribe(JointState, 'thrusters/shaft_speed')
    probe.subscribe(JointState, 'thrusters/cmd_thrust')
    probe.subscribe(JointState, 'thrusters/availability', qos=AVAILABILITY_QOS)
    assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0, 20)
    assert wait_until(lambda: probe.node.count_publishers('thrusters/availability') > 0, 20)
    commander = Commander(probe, wrench)
    time.sleep(settle)
    return commander


def error_fraction(msg, command) -> float:
    return float(np.linalg.norm(np.array(wrench_values(msg)) - command)
                 / np.linalg.norm(command))


@pytest.fixture
def pipeline(ros):
    with Pipeline() as p:
        yield p


def test_stuck_vertical_thruster_is_isolated_and_the_wrench_restored(pipeline, probe):
    name = 'heave_bow_port'
    i = NAMES.index(name)
    command = np.array(HEAVE_PITCH)
    commander = start(probe, HEAVE_PITCH)
    try:
        settled = probe.all('estimated_wrench')[-20:]
        assert settled and all(error_fraction(m, command) < 0.03 for m in settled)
        steady = np.mean([m.velocity[i] for m in probe.all('thrusters/shaft_speed')[-20:]])
        assert steady > 20.0  # the thruster works for this command
        t_request = time.monotonic()
        set_fault(probe, name, 'stuck')
        error = probe.wait_for('/diagnostics', lambda m: (
            (s := thruster_status(m, name)) is not None and s.level == DiagnosticStatus.ERROR),
            timeout=10.0, since=t_request)
        assert error is not None, 'no ERROR status for the stuck thruster'
        time.sleep(2.0)
    finally:
        commander.stop()

    # fault onset: the last reading of the thruster before its speed started to fall
    speeds = probe.since('thrusters/shaft_speed', t_request - 0.5)
    falling = next(k for k, m in enumerate(speeds) if m.velocity[i] < 0.97 * steady)
    onset = stamp_s(speeds[falling - 1])
    latency = stamp_s(error) - onset
    status = thruster_status(error, name)
    assert values(status)['decision'] == 'failed'
    others = [thruster_status(error, n) for n in NAMES if n != name]
    assert all(s.level == DiagnosticStatus.OK for s in others)
    print(f'stuck {name}: ERROR on /diagnostics {latency * 1e3:.0f} ms after the onset')
    assert latency <= 0.3

    availability = probe.last('thrusters/availability')
    assert list(availability.name) == NAMES and availability.effort[i] == 0.0
    assert all(availability.effort[k] == 1.0 for k in range(len(NAMES)) if k != i)
    # reallocated: the commands stop using the failed thruster
    thrusts = probe.since('thrusters/cmd_thrust', t_request)
    assert thrusts[-1].effort[i] == 0.0 and abs(thrusts[0].effort[i]) > 1.0

    estimates = [m for m in probe.since('estimated_wrench', t_request) if stamp_s(m) > onset]
    late = [m for m in estimates if stamp_s(m) >= onset + 1.0]
    assert len(late) >= 50
    assert all(error_fraction(m, command) <= 0.03 for m in late), \
        max(error_fraction(m, command) for m in late)
    worse = [stamp_s(m) - onset for m in estimates if error_fraction(m, command) > 0.03]
    print(f'estimated wrench back within 3 % of the command {max(worse, default=0.0):.2f} s '
          'after the onset')


def test_degraded_and_dead_sensor_are_told_apart(pipeline, probe):
    fouled, blind = 'heave_stern_port', 'sway_bow'
    wrench = [60.0, 40.0, 100.0, 0.0, 40.0, 10.0]
    command = np.array(wrench)
    commander = start(probe, wrench)
    try:
        t_request = time.monotonic()
        set_fault(probe, fouled, 'efficiency', 0.5)
        set_fault(probe, blind, 'hall_dead')
        assert probe.wait_for('/diagnostics', lambda m: decision(m, blind) == 'sensor_fault',
                              10.0, t_request)
        assert probe.wait_for('/diagnostics', lambda m: decision(m, fouled) == 'degraded',
                              10.0, t_request)
        time.sleep(3.0)  # the efficiency estimate settles
        t_settled = time.monotonic()
        time.sleep(1.2)
    finally:
        commander.stop()
    diagnostics = estimator_diagnostics(probe, t_settled)
    assert diagnostics
    last = diagnostics[-1]
    degraded = thruster_status(last, fouled)
    assert degraded.level == DiagnosticStatus.WARN
    efficiency = float(values(degraded)['efficiency'])
    print(f'{fouled}: degraded, efficiency estimate {efficiency:.3f}')
    assert abs(efficiency - 0.5) <= 0.1
    sensor = thruster_status(last, blind)
    assert sensor.level == DiagnosticStatus.WARN and values(sensor)['decision'] == 'sensor_fault'
    # a sensor fault never counts as a failed thruster, anywhere after the fault
    for msg in estimator_diagnostics(probe, t_request):
        assert decision(msg, blind) in ('ok', 'sensor_fault')
        assert decision(msg, fouled) in ('ok', 'degraded')
    availability = probe.last('thrusters/availability').effort
    assert availability[NAMES.index(blind)] == 1.0
    assert availability[NAMES.index(fouled)] == pytest.approx(efficiency, abs=0.02)
    # the dead Hall sensor did not make the estimate jump: its thrust comes from the command
    # (what is left is the fouled thruster's thrust shortfall, shown as it really is)
    estimates = probe.since('estimated_wrench', t_request)
    blind_thrust = probe.since('thrusters/cmd_thrust', t_settled)[-1].effort[NAMES.index(blind)]
    assert abs(blind_thrust) > 5.0
    jumps = [np.linalg.norm(np.subtract(wrench_values(b), wrench_values(a)))
             for a, b in zip(estimates, estimates[1:])]
    assert max(jumps) < 0.5 * abs(blind_thrust), max(jumps)
    assert error_fraction(estimates[-1], command) < 0.5


def test_random_command_steps_raise_no_false_alarm(pipeline, probe):
    rng = np.random.default_rng(5)
    lo = -CFG.column('max_reverse_thrust') * 0.6
    hi = CFG.column('max_forward_thrust') * 0.6
    commander = start(probe, [0.0] * 6, settle=2.0)
    steps = 0
    try:
        t_start = time.monotonic()
        while time.monotonic() - t_start < 12.0:
            thrust = rng.uniform(lo, hi) * (rng.random(len(NAMES)) < 0.8)
            commander.wrench = list(CFG.geometry.full @ thrust)
            steps += 1
            time.sleep(rng.uniform(0.3, 1.5))
        time.sleep(1.2)
    finally:
        commander.stop()
    estimator = estimator_diagnostics(probe, t_start)
    assert len(estimator) >= 10
    alarms = [(s.name, s.message) for m in estimator for s in m.status
              if ': thruster ' in s.name and s.level != DiagnosticStatus.OK]
    availability = probe.since('thrusters/availability', t_start)
    assert len(availability) >= 0.7 * 12.0 / AVAILABILITY_PERIOD  # the heartbeat, all ones
    print(f'{steps} random command steps in 12 s: {len(alarms)} false alarms')
    assert not alarms
    assert all(all(v == 1.0 for v in m.effort) for m in availability)
    allocation = [s for m in estimator for s in m.status
                  if s.name == 'estimator_node: allocation']
    assert allocation and all(s.level == DiagnosticStatus.OK for s in allocation)
    assert values(allocation[-1])['available_thrusters'] == str(len(NAMES))
