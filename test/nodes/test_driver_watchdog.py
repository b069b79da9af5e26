"""Topic-level tests of thruster_driver_node's watchdog, voltage commands sent directly.

The driver must stop trusting voltage commands ``command_timeout`` after the last
one arrived, whatever their stamps, and ramp every amplifier input to 0 V at
``watchdog_ramp_rate``, then brake the rotors to a stop (``watchdog_brake``): the
true thrust of every thruster is zero within the timeout plus the ramp time plus
0.2 s. The amplifier current (thrusters/motor_current, G (v + b) with b = 0 here)
shrinks along the ramp, then opposes the motion until the rotor stops.
"""

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState

from netns import ramp_time
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, NodeProcess, wait_until

CFG = load_config(str(CONFIG))
NAMES = list(CFG.names)
STATUS = 'thruster_driver_node: watchdog'
MARGIN = 0.2  # s: allowed on top of command_timeout + ramp time
# Mixed signs and sizes; the largest (4 V) makes a 0.2 s ramp at the default 20 V/s.
VOLTS = np.array([3.0, -2.0, 1.5, -1.5, 2.5, -2.5, 1.2, 4.0])
RESUME_VOLTS = np.array([-1.0, 2.0, -2.5, 1.5, 1.0, 3.0, -3.0, 2.0])


def expected_current(volts):
    gain = np.array([t.plant.amplifier_gain for t in CFG.thrusters])
    bias = np.array([t.plant.offset_bias for t in CFG.thrusters])
    limit = np.array([t.plant.current_limit for t in CFG.thrusters])
    return np.clip(gain * (volts + bias), -limit, limit)


@pytest.fixture(scope='module')
def driver(ros):
    node = NodeProcess('thruster_driver_node')
    yield node
    node.stop()


class Bench:
    """The probe wired to the driver: voltage commands out, currents, thrusts, diagnostics in."""

    def __init__(self, probe):
        self.probe = probe
        for topic in ('thrusters/motor_current', 'thrusters/true_thrust'):
            probe.subscribe(JointState, topic)
        probe.subscribe(DiagnosticArray, '/diagnostics')
        self.pub = probe.publisher(JointState, 'thrusters/cmd_voltage')

    def drive(self, volts, duration: float, stamp_offset: float = 0.0,
              rate: float = 50.0) -> float:
        """Publish ``volts`` at ``rate`` stamped now + ``stamp_offset``; the wall-clock
        time of the last (the driver stamps its outputs with that clock)."""
        end = time.monotonic() + duration
        while True:
            stamp = time.time_ns() + int(stamp_offset * 1e9)
            msg = JointState(name=NAMES, effort=[float(v) for v in volts])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
            self.pub.publish(msg)
            last = time.time()
            if time.monotonic() >= end:
                return last
            time.sleep(1.0 / rate)

    def status(self, predicate=lambda s: True, since: float = 0.0, timeout=5.0):
        """The driver's watchdog status from the first diagnostics stamped after ``since``
        that match."""
        found = self.first('/diagnostics', lambda m: any(
            s.name == STATUS and predicate(s) for s in m.status), since, timeout)
        return None if found is None else next(s for s in found[1].status if s.name == STATUS)

    def stamped(self, topic, start, end) -> list:
        """(stamp, message) of the messages stamped in [start, end]."""
        with self.probe.lock:
            stamped = [(stamp_of(m), m) for _, m in self.probe.messages.get(topic, [])]
        return [(t, m) for t, m in stamped if start <= t <= end]

    def first(self, topic, predicate, since, timeout=10.0):
        """(stamp, message) of the first message stamped after ``since`` matching."""
        found = self.probe.wait_for(topic, lambda m: stamp_of(m) >= since and predicate(m),
                                    timeout)
        return None if found is None else (stamp_of(found), found)


def stamp_of(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


@pytest.fixture
def bench(driver, probe):
    b = Bench(probe)
    assert wait_until(lambda: b.pub.get_subscription_count() > 0, 15), driver.output()
    assert b.status(timeout=10) is not None, 'no driver diagnostics'
    return b


def stop_and_check(bench, volts, last: float) -> dict:
    """After the commands stop at ``last`` (wall clock): the checks of the stop; the
    measured times. Times of the driver's outputs are their stamps, so a busy probe
    does not add its own delays to the driver's."""
    timeout = CFG.command_timeout
    current = expected_current(volts)
    steady = bench.stamped('thrusters/true_thrust', last - 0.3, last)
    assert steady, 'no true thrust before the stop'
    ramp = ramp_time(CFG, volts)
    zero_current = bench.first('thrusters/motor_current', lambda m: not any(m.effort), last)
    assert zero_current is not None, 'the amplifier current never reached zero'
    zero_thrust = bench.first('thrusters/true_thrust', lambda m: not any(m.effort), last)
    assert zero_thrust is not None, 'the true thrust never reached zero'
    took = {'current_zero_s': zero_current[0] - last, 'thrust_zero_s': zero_thrust[0] - last,
            'ramp_s': ramp}
    print(f'after the last command: {took}')
    assert took['thrust_zero_s'] <= timeout + ramp + MARGIN, took
    assert took['current_zero_s'] <= timeout + ramp + MARGIN, took

    currents = [(t, np.array(m.effort)) for t, m in
                bench.stamped('thrusters/motor_current', last - 0.5, zero_current[0])]
    # Driven until the timeout: the driver cannot trip before its last arrival + timeout.
    before = [c for t, c in currents if t < last + timeout]
    assert before and all(np.allclose(c, current, atol=1e-9) for c in before)
    # A ramp, not a step: intermediate currents, every one shrinking, until the brake.
    ramping = [c for t, c in currents if t >= last + timeout and c @ current > 0]
    magnitudes = np.array([np.abs(c) for c in ramping])
    assert np.all(np.diff(magnitudes, axis=0) <= 1e-12)
    assert np.sum((magnitudes[:, -1] > 0) & (magnitudes[:, -1] < abs(current[-1]))) >= 3
    # Then the brake: no rotor keeps going or restarts, every thrust only shrinks to zero,
    # from the trip on. The trip counts from the last command's arrival, which a loaded
    # machine delays past ``last``; until then the rotors may still be settling.
    tripped = next(t for t, c in currents
                   if t >= last + timeout and not np.allclose(c, current, atol=1e-9))
    after = [np.abs(m.effort) for _, m in
             bench.stamped('thrusters/true_thrust', tripped, zero_thrust[0])]
    assert np.all(np.diff(np.array(after), axis=0) <= 1e-9)
    return took


@pytest.mark.parametrize('stamp_offset', [0.0, 3600.0, -3600.0],
                         ids=['stamped_now', 'stamped_an_hour_ahead', 'stamped_an_hour_ago'])
def test_stopped_commands_ramp_every_thruster_to_zero(bench, stamp_offset):
    before = bench.status()
    trips = int(values(before)['watchdog_trips'])
    last = bench.drive(VOLTS, 2.0, stamp_offset)
    running = bench.stamped('thrusters/motor_current', last - 0.3, last)
    # Commands with any stamp are taken while they arrive...
    assert running and np.allclose(running[-1][1].effort, expected_current(VOLTS), atol=1e-9)
    thrust = np.array(bench.stamped('thrusters/true_thrust', last - 0.3, last)[-1][1].effort)
    assert np.all(np.sign(thrust) == np.sign(VOLTS)), thrust
    # ...and do not keep the thrusters running once they stop.
    stop_and_check(bench, VOLTS, last)
    status = bench.status(lambda s: int(values(s)['watchdog_trips']) > trips, since=last)
    assert status is not None, 'the diagnostics never reported the trip'
    assert status.level == DiagnosticStatus.WARN
    assert 'no fresh voltage command' in status.message, status.message
    assert int(values(status)['watchdog_trips']) == trips + 1


def test_a_fresh_command_resumes_after_a_trip(bench, driver):
    last = bench.drive(VOLTS, 1.0)
    stop_and_check(bench, VOLTS, last)
    tripped = bench.status(lambda s: s.level == DiagnosticStatus.WARN, since=last)
    assert tripped is not None
    trips = int(values(tripped)['watchdog_trips'])
    t0 = time.time()
    bench.drive(RESUME_VOLTS, 1.5)
    resumed = bench.first('thrusters/motor_current',
                          lambda m: np.allclose(m.effort, expected_current(RESUME_VOLTS),
                                                atol=1e-9), t0)
    assert resumed is not None and resumed[0] - t0 <= 2.0
    thrust = np.array(bench.probe.last('thrusters/true_thrust').effort)
    assert np.all(np.sign(thrust) == np.sign(RESUME_VOLTS)), thrust
    status = bench.status(lambda s: s.level == DiagnosticStatus.OK, since=resumed[0])
    assert status is not None and status.message == 'running'
    assert int(values(status)['watchdog_trips']) == trips
    log = driver.output()
    assert 'voltage commands resumed: thrusters driven again' in log, log
    assert log.count('(is the allocator running?)') >= 1, log


# The driver's log lines about pauses in the voltage commands.
SILENCE = '(is the allocator running?): ramping every amplifier input to 0 V'
ALLOCATOR_STOPPED = 'the allocator stopped commanding (0 V on every thruster'
RESUMED = 'voltage commands resumed: thrusters driven again'


def test_the_allocators_own_watchdog_zeros_are_said_once(ros, probe, tmp_path):
    """The real allocator in front of the driver: when cmd_wrench stops, the allocator's
    watchdog sends 0 V on every thruster (up to its 0.1 s period after the driver's own
    watchdog trips, on the same command_timeout). The driver's log says that once, in
    those words, not a trip and a release 10 ms apart; and once when commands resume."""
    from geometry_msgs.msg import WrenchStamped
    ns = '/watchdog_words'
    nodes = {name: NodeProcess(name, namespace=ns, log_dir=tmp_path)
             for name in ('allocator_node', 'thruster_driver_node')}
    try:
        wrench = probe.publisher(WrenchStamped, f'{ns}/cmd_wrench')
        probe.subscribe(JointState, f'{ns}/thrusters/motor_current')
        assert wait_until(lambda: wrench.get_subscription_count() > 0, 15), \
            nodes['allocator_node'].output()

        def drive(duration):
            end = time.monotonic() + duration
            while time.monotonic() < end:
                msg = WrenchStamped()
                msg.header.frame_id = CFG.frame_id
                msg.header.stamp = probe.node.get_clock().now().to_msg()
                msg.wrench.force.x = 40.0
                wrench.publish(msg)
                time.sleep(0.02)

        def current_is(predicate):
            latest = probe.last(f'{ns}/thrusters/motor_current')
            return latest is not None and predicate(np.array(latest.effort))

        driver = nodes['thruster_driver_node']
        for _ in range(2):  # twice: stop and resume each time
            drive(1.0)
            assert wait_until(lambda: current_is(lambda c: np.any(c != 0.0)), 5), \
                driver.output()
            stopped = driver.output().count(ALLOCATOR_STOPPED)
            assert wait_until(lambda: driver.output().count(ALLOCATOR_STOPPED) > stopped,
                              CFG.command_timeout + 3.0), driver.output()
            assert wait_until(lambda: current_is(lambda c: not np.any(c)), 5)
            time.sleep(0.5)  # the allocator keeps sending its zeros: nothing more is said
        drive(0.5)
        assert wait_until(lambda: driver.output().count(RESUMED) == 2, 5), driver.output()
    finally:  # the driver first: once the allocator stops, its silence would be reported
        codes = {name: nodes[name].stop() for name in ('thruster_driver_node', 'allocator_node')}
    log = driver.output()
    assert log.count(ALLOCATOR_STOPPED) == 2 and log.count(RESUMED) == 2, log
    assert SILENCE not in log and 'released' not in log, log
    assert codes == {'allocator_node': 0, 'thruster_driver_node': 0}, codes
