"""RViz markers: the geometry and colours from arrays, then the real thruster_markers_node."""

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.nodes.thruster_markers_node import (COLOURS, DERATED, ESTIMATED_ALPHA,
                                                          ESTIMATED_OK_COLOUR, FAILED, LATCHED_QOS,
                                                          NAMESPACES, OK, SATURATED, Layout,
                                                          marker_array, thrust_status)
from support import CONFIG, NODES, ROOT, NodeProcess, Pipeline, wait_until

LPN = 0.01  # m/N used where a fixed scale makes the expected tips easy to write


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(CONFIG))


@pytest.fixture(scope='module')
def layout(cfg):
    return Layout.from_config(cfg)


def by_ns(array: MarkerArray) -> dict:
    out = {}
    for m in array.markers:
        out.setdefault(m.ns, {})[m.id] = m
    return out


def xyz(point):
    return np.array([point.x, point.y, point.z])


def rgb(marker):
    return pytest.approx((marker.color.r, marker.color.g, marker.color.b), abs=1e-6)


def test_arrows_start_at_the_thruster_and_point_along_the_thrust(layout):
    thrust = np.array([200.0, -90.0, 60.0, -30.0, 20.0, -10.0, 90.0, -35.0])
    ma = by_ns(marker_array(layout, thrust, None, layout.capacity, LPN, 'base_link', None, 0.3))
    for i in range(len(layout.names)):
        arrow = ma['commanded_thrust'][i]
        assert arrow.type == Marker.ARROW and arrow.action == Marker.ADD
        start, end = xyz(arrow.points[0]), xyz(arrow.points[1])
        np.testing.assert_allclose(start, layout.positions[i])
        # reverse thrust points against the thruster's forward direction
        np.testing.assert_allclose(end - start, layout.directions[i] * thrust[i] * LPN)
        assert arrow.header.frame_id == 'base_link' and arrow.frame_locked


def test_statuses_from_bounds_and_capacity(layout):
    upper, lower = layout.max_forward_thrust, -layout.max_reverse_thrust
    thrust = np.array([upper[0], lower[1], 10.0, 10.0, 0.5 * upper[4], 0.0, 0.0, -1.0])
    capacity = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.0, 1.0, 1.0])
    status = thrust_status(thrust, lower * capacity, upper * capacity, capacity)
    assert status == [SATURATED, SATURATED, OK, DERATED, SATURATED, FAILED, OK, OK]


def test_marker_sets_colours_and_labels(layout):
    n = len(layout.names)
    commanded = np.full(n, 20.0)
    commanded[0] = layout.max_forward_thrust[0]  # at its bound
    estimated = commanded * 0.98
    estimated[0] = commanded[0] * 0.995  # within 1 % of the bound: saturated too
    capacity = np.ones(n)
    capacity[2] = 0.0  # failed: the allocator gives it nothing
    commanded[2] = estimated[2] = 0.0
    capacity[3] = 0.5
    ma = by_ns(marker_array(layout, commanded, estimated, capacity, LPN, 'base_link', None,
                            0.3))
    assert set(ma) == set(NAMESPACES)
    assert all(len(ma[ns]) == n for ns in NAMESPACES)
    cmd, est, spheres, labels = (ma['commanded_thrust'], ma['estimated_thrust'],
                                 ma['thrusters'], ma['labels'])
    assert rgb(cmd[0]) == COLOURS[SATURATED] and rgb(est[0]) == COLOURS[SATURATED]
    assert rgb(cmd[1]) == COLOURS[OK] and rgb(est[1]) == ESTIMATED_OK_COLOUR
    assert rgb(cmd[3]) == COLOURS[DERATED]
    assert cmd[1].color.a == 1.0 and est[1].color.a == pytest.approx(ESTIMATED_ALPHA)
    assert est[1].scale.x < cmd[1].scale.x  # thinner, so both stay visible when they overlap
    # zero thrust draws no degenerate arrow; the failed thruster shows by its sphere and label
    assert cmd[2].action == Marker.DELETE and est[2].action == Marker.DELETE
    assert rgb(spheres[2]) == COLOURS[FAILED] and rgb(spheres[4]) == COLOURS[OK]
    np.testing.assert_allclose(xyz(spheres[5].pose.position), layout.positions[5])
    assert labels[0].type == Marker.TEXT_VIEW_FACING
    assert labels[0].text.splitlines() == [layout.names[0],
                                           f'cmd +{commanded[0]:.1f} N  est '
                                           f'+{estimated[0]:.1f} N', 'saturated']
    assert 'failed' in labels[2].text and 'derated 50%' in labels[3].text
    assert rgb(labels[2]) == COLOURS[FAILED] and rgb(labels[1]) == (1.0, 1.0, 1.0)


def test_missing_stream_is_deleted_and_labelled(layout):
    ma = by_ns(marker_array(layout, None, np.full(8, 5.0), layout.capacity, LPN, 'base_link',
                            None, 0.3))
    assert all(m.action == Marker.DELETE for m in ma['commanded_thrust'].values())
    assert all(m.action == Marker.ADD for m in ma['estimated_thrust'].values())
    assert 'cmd --  est +5.0 N' in ma['labels'][0].text


@pytest.mark.parametrize('config', ['sauvim.yaml', 'bluerov2_heavy.yaml', 'bluerov2.yaml'])
def test_automatic_scale_fits_the_vehicle(config):
    layout = Layout.from_config(load_config(str(ROOT / 'config' / config)))
    lpn = layout.auto_length_per_newton()
    spread = max(np.linalg.norm(a - b) for a in layout.positions for b in layout.positions)
    assert layout.full_scale_thrust * lpn == pytest.approx(0.5 * spread)


# --- the node ------------------------------------------------------------------------------

def thrust_msg(names, values, stamp=None):
    msg = JointState()
    msg.name = list(names)
    msg.effort = [float(v) for v in values]
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


@pytest.fixture
def markers_node(ros, probe, cfg):
    # the estimator latches availability: this one is published before the node starts
    latched = probe.publisher(JointState, 'thrusters/availability', qos=LATCHED_QOS)
    latched.publish(thrust_msg(cfg.names, [1.0] * (len(cfg.names) - 1) + [0.0]))
    node = NodeProcess('thruster_markers_node', params={'markers.length_per_newton': LPN})
    yield node
    assert node.stop() == 0, node.output()


def test_node_draws_inputs_availability_and_rejects_bad_messages(markers_node, probe, cfg):
    names = cfg.names
    n = len(names)
    probe.subscribe(MarkerArray, 'thrusters/markers')
    cmd_pub = probe.publisher(JointState, 'thrusters/cmd_thrust')
    est_pub = probe.publisher(JointState, 'thrusters/estimated_thrust')
    avail_pub = probe.publisher(JointState, 'thrusters/availability', qos=qos_profile_sensor_data)
    assert wait_until(lambda: all(p.get_subscription_count() > 0
                                  for p in (cmd_pub, est_pub, avail_pub))
                      and probe.last('thrusters/markers') is not None, 20), markers_node.output()
    # the late-started node got the latched availability: the last thruster is failed
    assert probe.wait_for('thrusters/markers', lambda m: rgb(by_ns(m)['thrusters'][n - 1])
                          == COLOURS[FAILED], timeout=5) is not None
    commanded = np.linspace(-30.0, 60.0, n)
    commanded[0] = cfg.thrusters[0].max_forward_thrust
    estimated = commanded - 1.0
    stamp = probe.node.get_clock().now().to_msg()

    def drawn(m, ns='commanded_thrust', i=1):
        markers = by_ns(m)
        return ns in markers and markers[ns][i].action == Marker.ADD

    def publish_for(seconds, availability=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            cmd_pub.publish(thrust_msg(names, commanded, stamp))
            est_pub.publish(thrust_msg(names, estimated, stamp))
            if availability is not None:
                avail_pub.publish(thrust_msg(names, availability))
            time.sleep(0.05)

    publish_for(1.0)
    m = probe.wait_for('thrusters/markers', lambda m: drawn(m) and drawn(m, 'estimated_thrust'),
                       timeout=5)
    assert m is not None, markers_node.output()
    ma = by_ns(m)
    assert ma['commanded_thrust'][1].header.stamp == stamp  # stamps propagate
    assert ma['commanded_thrust'][1].header.frame_id == cfg.frame_id
    for i, t in enumerate(cfg.thrusters):
        for ns, values in (('commanded_thrust', commanded), ('estimated_thrust', estimated)):
            arrow = ma[ns][i]
            if arrow.action == Marker.ADD:
                np.testing.assert_allclose(xyz(arrow.points[1]) - xyz(arrow.points[0]),
                                           np.array(t.direction) * values[i] * LPN, atol=1e-9)
    assert rgb(ma['commanded_thrust'][0]) == COLOURS[SATURATED]
    assert rgb(ma['commanded_thrust'][1]) == COLOURS[OK]

    # a health monitor reports thruster 1 failed and thruster 2 at half capacity
    availability = np.ones(n)
    availability[1], availability[2] = 0.0, 0.5
    publish_for(0.5, availability)
    m = probe.wait_for('thrusters/markers',
                       lambda m: rgb(by_ns(m)['thrusters'][1]) == COLOURS[FAILED], timeout=5)
    assert m is not None, markers_node.output()
    assert 'failed' in by_ns(m)['labels'][1].text
    assert rgb(by_ns(m)['thrusters'][2]) in (COLOURS[DERATED], COLOURS[SATURATED])

    # bad messages are rejected by name and the node keeps drawing the last good state
    probe.subscribe(DiagnosticArray, '/diagnostics')
    cmd_pub.publish(thrust_msg(['nope'] + list(names[1:]), commanded))
    avail_pub.publish(thrust_msg(names, np.full(n, 2.0)))
    t_bad = time.monotonic()
    assert probe.wait_for('thrusters/markers', since=t_bad, timeout=5) is not None
    assert wait_until(lambda: 'unknown thruster name(s): nope' in markers_node.output(), 5)
    assert probe.wait_for('/diagnostics', lambda d: any(
        s.name == 'thruster_markers_node: markers'
        and {v.key: v.value for v in s.values}['rejected_messages'] == '2'
        for s in d.status), timeout=5) is not None
    assert rgb(by_ns(probe.last('thrusters/markers'))['thrusters'][1]) == COLOURS[FAILED]

    # silent inputs go stale and their arrows are deleted
    t_stop = time.monotonic()
    assert probe.wait_for('thrusters/markers', lambda m: not drawn(m), since=t_stop,
                          timeout=5) is not None
    assert markers_node.proc.poll() is None


def test_markers_follow_the_real_pipeline(ros, probe, cfg):
    with Pipeline(nodes=NODES + ('thruster_markers_node',)) as pipeline:
        probe.subscribe(MarkerArray, 'thrusters/markers')
        probe.subscribe(JointState, 'thrusters/cmd_thrust')
        probe.subscribe(WrenchStamped, 'estimated_wrench')
        # idle, the allocator republishes zero thrust and the estimator zero estimates: wait
        # until the markers node has both streams (a stale one is labelled '--')
        assert probe.wait_for('thrusters/markers',
                              lambda m: '--' not in by_ns(m)['labels'][0].text,
                              timeout=20) is not None
        assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0, 15)
        probe.command([100.0, 0.0, 0.0, 0.0, 0.0, 20.0], duration=2.5)
        layout = Layout.from_config(cfg)
        lpn = layout.auto_length_per_newton()
        ma = by_ns(probe.last('thrusters/markers'))
        thrust = np.array(probe.last('thrusters/cmd_thrust').effort)
        for i in range(len(cfg.names)):
            for ns in ('commanded_thrust', 'estimated_thrust'):
                arrow = ma[ns][i]
                assert arrow.action == Marker.ADD, (ns, i)
                length = np.linalg.norm(xyz(arrow.points[1]) - xyz(arrow.points[0]))
                # estimated follows commanded within the Hall quantisation and settling
                assert length == pytest.approx(abs(thrust[i]) * lpn, rel=0.05, abs=2.0 * lpn)
        assert pipeline['thruster_markers_node'].proc.poll() is None
