"""ardusub_bridge, the executable, against the ArduSub 4.5 peer on loopback: its topics, the
whole loop from cmd_wrench through allocator_node, fuzzed cmd_pwm, Ctrl-C, a stop with the
link down, and start-up errors."""

import math
import os
import random
import signal
import subprocess
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import BatteryState, JointState

from ardusub_peer import ArduSubPeer, free_udp_port
from support import ROOT, NodeProcess, executable, wait_until

HEAVY_ARDUSUB = ROOT / 'config' / 'bluerov2_heavy_ardusub.yaml'
NAMES = ['front_port', 'front_stbd', 'rear_port', 'rear_stbd', 'vertical_front_port',
         'vertical_front_stbd', 'vertical_rear_port', 'vertical_rear_stbd']
CHANNELS = dict(zip(NAMES, (2, 1, 4, 3, 6, 5, 8, 7)))
NEUTRAL = (1500,) * 8


@pytest.fixture
def peer():
    p = ArduSubPeer(free_udp_port(), armed=True)
    yield p
    p.close()


def bridge(peer, tmp_path, **params):
    return NodeProcess('ardusub_bridge', params_file=HEAVY_ARDUSUB,
                       params={'ardusub.url': f'udpin:127.0.0.1:{peer.port}', **params},
                       env={'ROS_HOME': str(tmp_path)}, log_dir=tmp_path)


def configured(peer, timeout=15.0):
    return wait_until(lambda: all(peer.function(c) == 50 + c for c in range(1, 9)), timeout)


def pwm_msg(values, names=NAMES):
    msg = JointState()
    msg.name = list(names)
    msg.effort = [float(v) for v in values]
    return msg


def fields_of(pulses):
    out = [0] * 8
    for name, value in zip(NAMES, pulses):
        out[CHANNELS[name] - 1] = int(round(value))
    return tuple(out)


def test_cmd_pwm_to_overrides_and_the_telemetry_topics(ros, probe, peer, tmp_path):
    node = bridge(peer, tmp_path)
    try:
        probe.subscribe(BatteryState, 'battery_state')
        probe.subscribe(JointState, 'thrusters/output_pwm')
        probe.subscribe(JointState, 'thrusters/shaft_speed')
        probe.subscribe(DiagnosticArray, '/diagnostics')
        assert configured(peer), node.output()
        pub = probe.publisher(JointState, 'thrusters/cmd_pwm')
        pulses = [1500 + 25 * (i + 1) for i in range(8)]
        assert wait_until(lambda: pub.get_subscription_count() > 0, 10)
        end = time.monotonic() + 8
        while time.monotonic() < end and not (peer.overrides and peer.overrides[-1][1][:8]
                                              == fields_of(pulses)):
            pub.publish(pwm_msg(pulses))
            time.sleep(0.02)
        assert peer.overrides[-1][1][:8] == fields_of(pulses), node.output()
        for _ in range(25):
            pub.publish(pwm_msg(pulses))
            time.sleep(0.02)
        battery = probe.wait_for('battery_state', lambda m: len(m.cell_voltage) == 4)
        assert battery is not None and battery.voltage == pytest.approx(15.8)
        assert battery.current == pytest.approx(-12.34)  # ROS: negative discharging
        output = probe.wait_for('thrusters/output_pwm',
                                lambda m: dict(zip(m.name, m.effort)).get('front_stbd')
                                == pulses[1])
        assert output is not None and set(output.name) == set(NAMES)
        speed = probe.wait_for('thrusters/shaft_speed',
                               lambda m: len(m.name) == 8 and all(v != 0 for v in m.velocity))
        assert speed is not None
        speeds = dict(zip(speed.name, speed.velocity))
        # front_stbd is reversed (pwm.forward 1100): a pulse above neutral turns it backwards
        assert speeds['front_stbd'] < 0 < speeds['rear_port']

        def diag(m):
            values = {kv.key: kv.value for s in m.status for kv in s.values}
            return values.get('overrides_confirmed') == 'True'
        status = probe.wait_for('/diagnostics', diag, timeout=5)
        assert status is not None
        names = {s.name for s in status.status}
        assert {'ardusub_bridge: ardusub link', 'ardusub_bridge: ardusub outputs'} <= names
    finally:
        assert node.stop() == 0
    assert [peer.function(c) for c in range(1, 9)] == list(range(33, 41))


def test_the_whole_loop_cmd_wrench_to_the_override_equals_cmd_pwm(ros, probe, peer, tmp_path):
    allocator = NodeProcess('allocator_node', params_file=HEAVY_ARDUSUB, log_dir=tmp_path)
    node = bridge(peer, tmp_path)
    try:
        probe.subscribe(JointState, 'thrusters/cmd_pwm')
        assert configured(peer), node.output()
        wrenches = ([20.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 15.0, -10.0, 0.0, 0.0, 2.0],
                    [-10.0, 5.0, 30.0, 1.0, -1.0, 0.0])
        for wrench in wrenches:
            probe.clear('thrusters/cmd_pwm')
            probe.command(wrench, 0.6)
            last = probe.last('thrusters/cmd_pwm')
            assert last is not None, allocator.output()
            pulses = dict(zip(last.name, last.effort))
            assert any(abs(p - 1500) > 5 for p in pulses.values())
            want = fields_of([pulses[n] for n in NAMES])
            got = peer.overrides[-1][1][:8] if peer.overrides else None
            assert got is not None and all(abs(g - w) <= 1 for g, w in zip(got, want)), \
                (got, want)
    finally:
        assert node.stop() == 0
        assert allocator.stop() == 0
    assert 'unknown parameter' not in allocator.output()


def test_fuzzed_cmd_pwm_never_sends_a_pulse_out_of_range(ros, probe, peer, tmp_path):
    node = bridge(peer, tmp_path)
    try:
        probe.subscribe(DiagnosticArray, '/diagnostics')
        assert configured(peer)
        pub = probe.publisher(JointState, 'thrusters/cmd_pwm')
        assert wait_until(lambda: pub.get_subscription_count() > 0, 10)
        rng = random.Random(7)
        specials = [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, 1099.9, 1900.1, 2500.0,
                    -1500.0]
        start = time.monotonic()
        for _ in range(400):
            values = [rng.choice(specials) if rng.random() < 0.2 else rng.uniform(900, 2100)
                      for _ in range(8)]
            names = list(NAMES)
            kind = rng.random()
            if kind < 0.1:
                names = names[:rng.randrange(8)]
            elif kind < 0.15:
                names[rng.randrange(8)] = 'not_a_thruster'
            elif kind < 0.2:
                values = values[:rng.randrange(8)]
            msg = JointState()
            msg.name, msg.effort = names, values
            pub.publish(msg)
            time.sleep(0.004)
        sent = [f for t, f in list(peer.overrides) if t >= start]
        assert sent
        for fields in sent:
            assert all(1100 <= v <= 1900 or v in (0, 65535) for v in fields[:8]), fields
            assert fields[8:] == (65535,) * 10
        assert node.proc.poll() is None

        def counted(m):
            values = {kv.key: kv.value for s in m.status for kv in s.values}
            return int(values.get('rejected_commands', 0)) > 50
        assert probe.wait_for('/diagnostics', counted, timeout=5) is not None
    finally:
        assert node.stop() == 0
    assert 'Traceback' not in node.output()


def _run_and_interrupt(peer, tmp_path, log):
    env = {**os.environ, 'ROS_HOME': str(tmp_path)}
    args = [executable('ardusub_bridge'), '--ros-args', '--params-file', str(HEAVY_ARDUSUB),
            '-p', f'ardusub.url:=udpin:127.0.0.1:{peer.port}']
    with open(log, 'w+b') as out:
        proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
        assert configured(peer), log.read_text()
        start = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(15)
    return code, log.read_text(), start


def test_ctrl_c_twice_exits_0_with_neutral_sent_and_functions_restored(ros, peer, tmp_path):
    for run in range(3):
        code, output, start = _run_and_interrupt(peer, tmp_path, tmp_path / f'run{run}.log')
        assert code == 0, output
        assert 'Traceback' not in output
        assert 'restored output functions' in output
        assert [peer.function(c) for c in range(1, 9)] == list(range(33, 41))
        stop_sent = [f for t, f in peer.overrides if t >= start]
        assert stop_sent[-1] == (0,) * 8 + (65535,) * 10  # released last
        assert stop_sent[-2][:8] == NEUTRAL


def test_a_stop_with_the_link_down_is_bounded_loud_and_leaves_a_params_file(ros, peer,
                                                                           tmp_path):
    node = bridge(peer, tmp_path, **{'ardusub.stop_timeout': 1.0})
    assert configured(peer)
    peer.silence(30)
    time.sleep(0.2)
    start = time.monotonic()
    assert node.stop() == 0
    assert time.monotonic() - start < 5
    output = node.output()
    assert 'OUTPUT FUNCTIONS NOT RESTORED' in output, output
    saved = tmp_path / 'sauvim_thrusters' / 'ardusub_sys1_servo_functions.parm'
    assert str(saved) in output
    lines = [line for line in saved.read_text().splitlines() if not line.startswith('#')]
    assert lines == [f'SERVO{c}_FUNCTION,{32 + c}' for c in range(1, 9)]


@pytest.mark.parametrize('params, field', [
    ({'ardusub.url': 'udpin:127.0.0.1:notaport'}, 'ardusub.url'),
    ({'ardusub.signing_key_file': '/nonexistent/signing.key'}, 'ardusub.signing_key_file'),
    ({'thrusters.front_port.channel': 1}, 'thrusters.front_stbd.channel'),
])
def test_bad_settings_stop_the_node_with_one_line_naming_the_field(ros, tmp_path, params,
                                                                     field):
    node = NodeProcess('ardusub_bridge', params_file=HEAVY_ARDUSUB, params=params,
                       env={'ROS_HOME': str(tmp_path)}, log_dir=tmp_path)
    assert node.wait(30) == 2
    errors = [line for line in node.output().splitlines() if 'configuration error' in line]
    assert len(errors) == 1 and f"'{field}'" in errors[0], node.output()
    assert 'Traceback' not in node.output()


def test_the_launch_file_starts_allocator_estimator_and_the_bridge():
    import importlib.util
    pytest.importorskip('launch_ros', reason='launch_ros is not installed (no ros2 launch)')
    from launch_ros.actions import Node
    spec = importlib.util.spec_from_file_location('ardusub_launch',
                                                  ROOT / 'launch' / 'ardusub.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    nodes = [e for e in module.generate_launch_description().entities if isinstance(e, Node)]
    assert [n.node_executable for n in nodes] == ['allocator_node', 'estimator_node',
                                                  'ardusub_bridge']
    assert all(n.node_package == 'sauvim_thrusters' for n in nodes)
