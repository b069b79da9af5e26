"""Topic-level tests of the whole pipeline: the three node executables as subprocesses."""

import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import CONFIG, NodeProcess, Pipeline, wait_until, wrench_msg, wrench_values


@pytest.fixture
def pipeline(ros):
    with Pipeline() as p:
        yield p


def test_feasible_wrench_is_reproduced_by_the_estimate(pipeline, probe):
    cfg = load_config(str(CONFIG))
    models = ThrusterModels.from_config(cfg)
    probe.subscribe(WrenchStamped, 'estimated_wrench')
    probe.subscribe(JointState, 'thrusters/cmd_voltage')
    probe.subscribe(JointState, 'thrusters/cmd_thrust')
    probe.subscribe(JointState, 'thrusters/shaft_speed')
    command = [100.0, 0.0, 0.0, 0.0, 0.0, 20.0]
    assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0, 15)
    probe.command(command, duration=2.5)  # settling
    t_settled = time.monotonic()
    probe.command(command, duration=0.5)
    estimates = [wrench_values(m) for m in probe.since('estimated_wrench', t_settled)]
    assert len(estimates) >= 20
    tolerance = 0.03 * np.linalg.norm(command) + 2.0
    for est in estimates:
        assert np.all(np.abs(np.array(est) - command) <= tolerance), est
    voltages = probe.last('thrusters/cmd_voltage')
    thrusts = probe.last('thrusters/cmd_thrust')
    assert list(voltages.name) == list(cfg.names)
    v = np.array(voltages.effort)
    assert np.all(np.abs(v) <= 10.0)
    np.testing.assert_allclose(v, models.thrust_to_voltage(np.array(thrusts.effort)), atol=1e-6)
    # the probe's own match to the driver may complete late on a loaded machine: wait for it
    speeds = probe.wait_for('thrusters/shaft_speed',
                            lambda m: np.any(np.abs(np.array(m.velocity)) > 1.0), timeout=10)
    assert speeds is not None and len(speeds.velocity) == len(cfg.names)


def test_nan_wrench_gives_no_output_and_the_node_survives(ros, probe):
    with Pipeline(nodes=('allocator_node',)) as p:
        probe.subscribe(JointState, 'thrusters/cmd_voltage')
        pub = probe.publisher(WrenchStamped, 'cmd_wrench')
        assert wait_until(lambda: pub.get_subscription_count() > 0, 15)
        time.sleep(0.3)
        probe.clear()
        t0 = time.monotonic()
        for _ in range(20):
            pub.publish(wrench_msg([float('nan'), 0, 0, 0, 0, 0],
                                   stamp=probe.node.get_clock().now().to_msg()))
            time.sleep(0.01)
        time.sleep(0.2)
        # Only watchdog zeros may appear: nothing that came from the NaN command.
        for msg in probe.since('thrusters/cmd_voltage', t0):
            assert all(v == 0.0 for v in msg.effort)
        pub.publish(wrench_msg([50.0, 0, 0, 0, 0, 0], stamp=probe.node.get_clock().now().to_msg()))
        assert probe.wait_for('thrusters/cmd_voltage', lambda m: any(v != 0 for v in m.effort),
                              timeout=5) is not None
        assert p['allocator_node'].proc.poll() is None
        assert 'rejected cmd_wrench' in p['allocator_node'].output()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('name', ['allocator_node', 'thruster_driver_node', 'estimator_node'])
def test_nodes_exit_zero_on_signal(ros, probe, name, sig):
    node = NodeProcess(name)
    # a signal before the interpreter has even imported rclpy is a plain kill: wait until up
    assert wait_until(lambda: name in probe.node.get_node_names(), 20), node.output()
    time.sleep(0.3)
    assert node.proc.poll() is None, node.output()
    assert node.stop(sig) == 0, node.output()
    assert 'Traceback' not in node.output()


@pytest.mark.parametrize('name', ['allocator_node', 'thruster_driver_node', 'estimator_node'])
@pytest.mark.parametrize('override, field', [
    ({'thrusters.sway_bow.direction': [0.0, 0.5, 0.0]}, 'thrusters.sway_bow.direction'),
    ({'thrusters.heave_bow_port.forward_slope': -2.0}, 'thrusters.heave_bow_port.forward_slope'),
    ({'thrusters.sway_bow.max_forward_thrust': 400.0}, 'thrusters.sway_bow.max_forward_thrust'),
])
def test_malformed_config_exits_non_zero_naming_the_field(ros, name, override, field):
    node = NodeProcess(name, params=override)
    code = node.wait(20)
    assert code != 0
    assert field in node.output()
    assert 'Traceback' not in node.output()


def test_missing_thruster_field_in_a_file_exits_non_zero(ros, tmp_path):
    text = CONFIG.read_text().replace('        reverse_slope: 11.58\n', '', 1)
    bad = tmp_path / 'missing.yaml'
    bad.write_text(text)
    node = NodeProcess('allocator_node', params_file=bad)
    assert node.wait(20) != 0
    assert "thrusters.surge_port.reverse_slope': is required" in node.output()
