"""use_sim_time: the driver stamps and integrates on the /clock a simulator publishes."""

import time

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from support import NodeProcess, wait_until

SIM_START = 1000.0  # s: far from wall time, so a wall-clock stamp cannot pass for it
SIM_STEP = 0.01  # s of simulated time per /clock message
WALL_PERIOD = 0.02  # s between /clock messages: the simulator runs at half real time


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def to_time(t: float) -> Time:
    sec = int(t)
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))


@pytest.fixture
def sim_time_driver(ros):
    node = NodeProcess('thruster_driver_node', params={'use_sim_time': True})
    yield node
    assert node.stop() == 0, node.output()


def test_shaft_speed_stamps_follow_the_simulated_clock(sim_time_driver, probe):
    probe.subscribe(JointState, 'thrusters/shaft_speed')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    clock_pub = probe.publisher(Clock, '/clock', qos=10)
    assert wait_until(lambda: clock_pub.get_subscription_count() > 0, 15), \
        sim_time_driver.output()
    time.sleep(1.0)
    # no /clock yet: simulated time stands still, so the timer-driven publisher is silent
    assert probe.all('thrusters/shaft_speed') == []
    sim, wall_start = SIM_START, time.monotonic()
    while time.monotonic() - wall_start < 4.0:
        clock_pub.publish(Clock(clock=to_time(sim)))
        sim += SIM_STEP
        time.sleep(WALL_PERIOD)
    wall_elapsed = time.monotonic() - wall_start
    sim_last = sim - SIM_STEP
    time.sleep(0.3)
    stamps = [seconds(m.header.stamp) for m in probe.all('thrusters/shaft_speed')]
    assert len(stamps) >= 50, sim_time_driver.output()
    assert all(SIM_START <= s <= sim_last + 1e-6 for s in stamps)
    assert stamps == sorted(stamps)
    sim_elapsed = sim_last - SIM_START
    assert sim_elapsed < 0.75 * wall_elapsed  # the two clocks really differ
    span = stamps[-1] - stamps[0]
    assert span == pytest.approx(sim_elapsed, abs=0.2)
    # publish_rate 100 Hz in simulated time, not in wall time
    assert len(stamps) <= 100.0 * sim_elapsed + 10
    # the simulation itself advances on simulated time: its clock starts with the first tick
    # and lags the newest /clock only by ticks a loaded machine has not run yet; wall time
    # would have put it at twice the simulated time
    reports = []
    for array in probe.all('/diagnostics'):
        for s in array.status:
            if s.hardware_id == '/thruster_driver_node' and s.name.endswith(': simulation'):
                values = {v.key: v.value for v in s.values}
                reports.append((seconds(array.header.stamp), float(values['simulated_time'])))
    assert reports, 'no simulation diagnostics'
    for stamp, simulated in reports:
        assert SIM_START <= stamp <= sim_last + 1e-6
        assert stamp - stamps[0] - 0.25 <= simulated <= stamp - SIM_START + 1e-6
