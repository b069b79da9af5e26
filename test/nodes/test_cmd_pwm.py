"""allocator_node's thrusters/cmd_pwm for ESC thrusters (config/bluerov2_heavy.yaml):
pulses within 1100..1900 us on each thruster's pwm map, the command's stamp, the ESC model's
input, and exactly neutral when the watchdog trips."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from sauvim_thrusters.allocation.allocator import make_allocator
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import NodeProcess, wait_until, wrench_msg
from support import HEAVY

CFG = load_config(str(HEAVY))
COMMAND = np.array([30.0, -10.0, 25.0, 1.0, -2.0, 4.0])


@pytest.fixture(scope='module')
def allocator(ros):
    node = NodeProcess('allocator_node', params_file=HEAVY)
    yield node
    node.stop()


def test_cmd_pwm_follows_the_command_and_goes_neutral_on_the_watchdog(allocator, probe):
    probe.subscribe(JointState, 'thrusters/cmd_pwm')
    probe.subscribe(JointState, 'thrusters/cmd_voltage')
    pub = probe.publisher(WrenchStamped, 'cmd_wrench')
    assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0
                      and probe.node.count_publishers('thrusters/cmd_pwm') > 0, 20)
    stamp = None
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        stamp = probe.node.get_clock().now().to_msg()
        pub.publish(wrench_msg(COMMAND, stamp=stamp))
        time.sleep(0.02)
    match = probe.wait_for('thrusters/cmd_pwm', lambda m: m.header.stamp == stamp, 5.0)
    assert match is not None, (probe.all('thrusters/cmd_pwm')[-1:], probe.all(
        'thrusters/cmd_voltage')[-1:], allocator.output())
    assert list(match.name) == list(CFG.names)
    pwm = np.array(match.effort)
    assert np.all((pwm >= 1100.0) & (pwm <= 1900.0))
    thrust = make_allocator(CFG).allocate(COMMAND).thrust
    voltage = ThrusterModels.from_config(CFG).thrust_to_voltage(thrust)
    expected = np.array([t.esc.pwm.to_pwm(v) for t, v in zip(CFG.thrusters, voltage)])
    np.testing.assert_allclose(pwm, expected, atol=1e-6)
    assert np.any(np.abs(pwm - 1500.0) > 100.0)
    # no more commands: within command_timeout plus the watchdog period, neutral pulses
    t_stop = time.monotonic()
    neutral = probe.wait_for('thrusters/cmd_pwm', lambda m: np.all(np.array(m.effort) == 1500.0),
                             CFG.command_timeout + 2.0, since=t_stop)
    assert neutral is not None
    time.sleep(0.3)  # and it keeps sending neutral, never a stale pulse
    for m in probe.since('thrusters/cmd_pwm', time.monotonic() - 0.25):
        assert np.all(np.array(m.effort) == 1500.0)


def test_no_cmd_pwm_without_esc_thrusters(ros, probe):
    # config/sauvim.yaml: amplifier thrusters only
    node = NodeProcess('allocator_node', namespace='/amplifiers')
    try:
        assert wait_until(lambda: '/amplifiers/thrusters/cmd_voltage' in dict(
            probe.node.get_topic_names_and_types()), 20), node.output()
        time.sleep(0.5)
        topics = dict(probe.node.get_topic_names_and_types())
        assert '/amplifiers/thrusters/cmd_pwm' not in topics
    finally:
        node.stop()
