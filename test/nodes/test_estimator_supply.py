"""estimator_node on battery_state (ESC thrusters, BlueROV2 Heavy), over topics: bad readings
are rejected and counted and disturb neither the estimate nor the verdicts; the detector
expects the ESC speeds at the battery's voltage, and at the nominal one once it goes stale."""

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import BatteryState, JointState

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import ROOT, NodeProcess, wait_until, wrench_values

HEAVY = ROOT / 'config' / 'bluerov2_heavy.yaml'
NS = '/estimator_supply'
INPUT = 5.0  # V, an input knot of the ESC model
SUPPLY = 13.0  # V: the speeds there are 20 % below the nominal 16 V's
BAD = (math.nan, math.inf, -math.inf, -16.0, 0.0, 1e30, 5.0, 40.0)


def supply_status(probe, since):
    name = 'estimator_node: supply'
    msg = probe.wait_for('/diagnostics', lambda m: any(s.name == name for s in m.status),
                         5.0, since=since)
    assert msg is not None
    status = next(s for s in msg.status if s.name == name)
    return status, {kv.key: kv.value for kv in status.values}


def thruster_levels(probe, since) -> set:
    return {s.level for m in probe.since('/diagnostics', since) for s in m.status
            if s.name.startswith('estimator_node: thruster ')}


def test_bad_battery_state_is_counted_and_disturbs_nothing(ros, probe):
    cfg = load_config(str(HEAVY), 'estimator_node')
    models = ThrusterModels.from_config(cfg)
    knot = list(models.esc_curves[0].input_knots).index(INPUT)
    speeds = np.array([c.speeds_at(SUPPLY)[knot] for c in models.esc_curves])
    expected_wrench = cfg.geometry.full @ models.thrust_from_speed(speeds)
    node = NodeProcess('estimator_node', params_file=HEAVY, namespace=NS,
                       params={'supply.stale_timeout': 0.6})
    try:
        probe.subscribe(DiagnosticArray, '/diagnostics')
        probe.subscribe(WrenchStamped, f'{NS}/estimated_wrench')
        battery = probe.publisher(BatteryState, f'{NS}/battery_state', qos=1000)
        speed_pub = probe.publisher(JointState, f'{NS}/thrusters/shaft_speed')
        assert wait_until(lambda: battery.get_subscription_count() > 0
                          and speed_pub.get_subscription_count() > 0, 20), node.output()

        def run(seconds, readings):
            """Steady speeds at SUPPLY (100 Hz, the applied input in effort) and, at 20 Hz,
            the battery readings ``readings(k)`` gives (a list, maybe empty)."""
            end, k = time.monotonic() + seconds, 0
            while time.monotonic() < end:
                msg = JointState(name=list(cfg.names), velocity=speeds.tolist(),
                                 effort=[INPUT] * len(cfg.names))
                msg.header.stamp = probe.node.get_clock().now().to_msg()
                speed_pub.publish(msg)
                if k % 5 == 0:
                    for voltage in readings(k // 5):
                        battery.publish(BatteryState(voltage=voltage))
                k += 1
                time.sleep(0.01)

        # good 13 V readings, and between them every kind of bad one, then a burst of them
        run(3.0, lambda j: [SUPPLY] + ([BAD[j % len(BAD)]] if j >= 5 else []))
        for i in range(50):
            battery.publish(BatteryState(voltage=(math.nan, -1.0, 1e9)[i % 3]))
        t0 = time.monotonic()
        run(1.0, lambda j: [SUPPLY])
        status, values = supply_status(probe, t0)
        assert status.level == DiagnosticStatus.OK, values
        assert len(BAD) <= int(values['rejected_readings']) <= 60 + 50
        assert float(values['last_reading_V']) == SUPPLY
        assert values['supply_in_use_V'].startswith('13, '), values
        assert int(values['supply_updates']) == 1  # one re-derivation: the first reading
        # at 13 V these speeds are healthy: every thruster ok throughout
        assert thruster_levels(probe, 0.0) == {DiagnosticStatus.OK}
        wrenches = [wrench_values(m) for m in probe.all(f'{NS}/estimated_wrench')]
        assert len(wrenches) > 100
        np.testing.assert_allclose(wrenches, np.tile(expected_wrench, (len(wrenches), 1)),
                                   atol=1e-6)
        # no more readings: stale after 0.6 s, back to the nominal supply, with a WARN
        t_stale = time.monotonic()
        run(1.2, lambda j: [])
        status, values = supply_status(probe, t_stale + 0.9)
        assert values['state'] == 'stale' and int(values['stale_events']) == 1, values
        assert values['supply_in_use_V'].startswith('16, ')
        assert status.level == DiagnosticStatus.WARN
        assert node.proc.poll() is None, node.output()
    finally:
        assert node.stop() == 0, node.output()
    assert 'Traceback' not in node.output()
