"""Supply compensation of ESC thrusters: the tracker, the allocator's bounds
moved in place, the supply.* parameters, a fuzzed battery_state over topics, and the closed
loop on a sagging battery with and without compensation (sauvim_demo --battery-sag)."""

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import BatteryState, JointState

from sauvim_thrusters.allocation.allocator import (ConstrainedAllocator, make_allocator,
                                                   objective_weights)
from sauvim_thrusters.vehicle.config import ConfigError, SupplyConfig, load_config
from sauvim_thrusters.demo import battery_sag as supply_demo
from sauvim_thrusters.allocation.supply import (MEASURED, NOMINAL, STALE, SUPPLY_RESOLUTION,
                                                SUPPLY_STEP, SupplyTracker, plausible_range,
                                                snapped)
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import NodeProcess, wait_until, wrench_msg, wrench_values
from support import HEAVY

CFG = load_config(str(HEAVY))


def tracker(**changes) -> SupplyTracker:
    cfg = SupplyConfig(**changes)
    return SupplyTracker(cfg, *plausible_range(cfg, ThrusterModels.from_config(CFG).esc_curves))


def test_plausible_range_is_the_models_bound_unless_configured():
    assert (tracker().low, tracker().high) == (9.0, 21.0)  # T200 tables 10-20 V, +-1 V
    t = tracker(min_voltage=12.0, max_voltage=17.5)
    assert (t.low, t.high) == (12.0, 17.5)


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf, -14.0, 0.0, 1e30, 8.99,
                                   21.01, 14, '14.0', None])
def test_bad_readings_are_rejected_with_the_reason(value):
    reason = tracker().validate(value)
    assert reason is not None and 'voltage' in reason


def test_readings_stale_timeout_and_compensation_off():
    t = tracker(stale_timeout=0.5)
    assert t.supply is None and t.state == NOMINAL  # nominal until a reading
    assert t.reading(14.0, now=10.0) and t.supply == 14.0 and t.state == MEASURED
    # within SUPPLY_RESOLUTION the supply in use stays (no re-derivation), but it is fresh
    assert not t.reading(14.0 + 0.5 * SUPPLY_RESOLUTION, now=10.3) and t.supply == 14.0
    assert not t.check(now=10.7)
    assert t.reading(13.5, now=10.7) and t.supply == 13.5
    assert t.check(now=11.3) and t.supply is None and t.state == STALE
    assert t.stale_events == 1 and not t.check(now=12.0)  # counted once per stale spell
    assert t.reading(13.4, now=12.1) and t.supply == 13.4
    off = tracker(compensation=False)
    assert not off.reading(13.0, now=1.0) and off.supply is None and off.readings == 1
    t.reconfigure(SupplyConfig(compensation=False), t.low, t.high)
    assert t.supply is None


def test_a_moving_supply_is_snapped_to_the_grid_within_the_resolution():
    t = tracker()
    rng = np.random.default_rng(5)
    readings = 16.8 - np.linspace(0.0, 3.8, 2000) + rng.normal(0.0, 0.02, 2000)
    applied = set()
    for k, v in enumerate(readings):
        if t.reading(float(v), now=0.01 * k):
            # a move lands on the SUPPLY_STEP grid, within half a step of the reading
            assert abs(t.supply - v) <= 0.5 * SUPPLY_STEP + 1e-12
            assert t.supply == snapped(t.supply)
        assert abs(t.supply - v) < SUPPLY_RESOLUTION  # the supply in use, always
        applied.add(t.supply)
    assert len(applied) <= 3.8 / SUPPLY_STEP + 20  # grid points, revisited under the noise


def test_supply_parameters_are_validated():
    with pytest.raises(ConfigError, match='supply.max_voltage'):
        CFG.with_values({'supply.min_voltage': 15.0, 'supply.max_voltage': 14.0})
    with pytest.raises(ConfigError, match='supply.stale_timeout'):
        CFG.with_values({'supply.stale_timeout': 0.0})
    with pytest.raises(ConfigError, match='supply.compensation'):
        CFG.with_values({'supply.compensation': 'yes'})
    cfg = CFG.with_values({'supply.stale_timeout': 2.5, 'supply.compensation': False})
    assert cfg.supply == SupplyConfig(compensation=False, stale_timeout=2.5)


@pytest.mark.parametrize('supply', [13.0, 14.8])
def test_bounds_moved_in_place_allocate_as_a_new_allocator(supply):
    """set_bounds gives bitwise the thrusts of an allocator built with those bounds."""
    models = ThrusterModels.from_config(CFG)
    models.set_supply_voltage(supply)
    reverse, forward = models.thrust_limits()
    assert np.all(forward < CFG.column('max_forward_thrust'))  # a weaker battery: less thrust
    moved = make_allocator(CFG)
    assert moved.set_bounds(-reverse, forward)
    weights = objective_weights(CFG)
    built = ConstrainedAllocator(CFG.geometry.full, CFG.geometry.axis_index, -reverse, forward,
                                 *weights, CFG.axis_weights)
    rng = np.random.default_rng(3)
    saturated = 0
    for _ in range(300):
        wrench = rng.normal(size=6) * rng.choice([10.0, 60.0, 250.0])
        a, b = moved.allocate(wrench), built.allocate(wrench)
        np.testing.assert_array_equal(a.thrust, b.thrust)
        np.testing.assert_array_equal(a.shortfall, b.shortfall)
        saturated += a.saturated
    assert 30 < saturated < 270  # both regimes were exercised
    # taking a thruster out needs a new allocator: refused, nothing changed
    lower, upper = -reverse, forward.copy()
    upper[0] = lower[0] = 0.0
    assert not moved.set_bounds(lower, upper)
    np.testing.assert_array_equal(moved.upper, forward)


def bad_battery_messages() -> list[BatteryState]:
    msgs = []
    for voltage in (math.nan, math.inf, -math.inf, -16.0, 0.0, 1e30, 3.4e38, 5.0, 40.0):
        msgs.append(BatteryState(voltage=voltage))
    return msgs


def wrong_field_message() -> BatteryState:
    """A plausible voltage with every other field nonsense: only voltage is read."""
    return BatteryState(voltage=14.0, current=math.nan, charge=math.inf, percentage=-7.0,
                        cell_voltage=[math.nan] * 4, temperature=math.inf)


def allocator_status(probe, since):
    msg = probe.wait_for('/diagnostics', lambda m: any(
        s.name == 'allocator_node: supply compensation' for s in m.status), 5.0, since=since)
    assert msg is not None
    status = next(s for s in msg.status if s.name == 'allocator_node: supply compensation')
    return status, {kv.key: kv.value for kv in status.values}


def test_fuzzed_battery_state_never_reaches_an_output(ros, probe):
    node = NodeProcess('allocator_node', params_file=HEAVY, namespace='/fuzz',
                       params={'supply.stale_timeout': 0.6})
    try:
        for topic, kind in (('thrusters/cmd_voltage', JointState),
                            ('thrusters/cmd_pwm', JointState),
                            ('allocation/achieved_wrench', WrenchStamped),
                            ('allocation/shortfall', WrenchStamped)):
            probe.subscribe(kind, f'/fuzz/{topic}')
        probe.subscribe(DiagnosticArray, '/diagnostics')
        battery = probe.publisher(BatteryState, '/fuzz/battery_state', qos=1000)
        assert wait_until(lambda: battery.get_subscription_count() > 0
                          and probe.node.count_subscribers('/fuzz/cmd_wrench') > 0
                          and probe.node.count_publishers('/fuzz/allocation/shortfall') > 0,
                          20), node.output()
        full = np.array([0.0, 0.0, 175.0, 0.0, 0.0, 0.0])  # attainable at 16 V, not at 13 V
        probe.command(full, 0.5, topic='/fuzz/cmd_wrench')
        nominal = probe.last('/fuzz/allocation/shortfall')
        assert nominal is not None and np.allclose(wrench_values(nominal), 0.0)
        bad = bad_battery_messages()
        burst = 300
        for m in bad:  # spaced: each one is taken (the subscription keeps the last 10)
            battery.publish(m)
            time.sleep(0.02)
        for i in range(burst):  # a burst of garbage, as fast as it goes
            battery.publish(BatteryState(voltage=(math.nan, -1.0, 1e9)[i % 3]))
        battery.publish(wrong_field_message())
        time.sleep(0.2)
        t0 = time.monotonic()
        pub = probe.publisher(WrenchStamped, '/fuzz/cmd_wrench')
        while time.monotonic() - t0 < 1.5:  # good, low readings at 20 Hz and the command
            battery.publish(BatteryState(voltage=13.0))
            pub.publish(wrench_msg(full, stamp=probe.node.get_clock().now().to_msg()))
            time.sleep(0.05)
        shortfall = wrench_values(probe.last('/fuzz/allocation/shortfall'))
        assert shortfall[2] > 5.0  # a weaker battery: less heave, and the shortfall says so
        status, values = allocator_status(probe, t0)
        assert len(bad) <= int(values['rejected_readings']) <= len(bad) + burst
        assert values['state'] in ('measured', 'stale')
        assert float(values['last_reading_V']) == 13.0
        time.sleep(0.8)  # the watchdog has tripped: only neutral pulses from here
        probe.clear('/fuzz/thrusters/cmd_pwm')
        t_stale = time.monotonic()
        status, values = allocator_status(probe, t_stale + 1.0)  # after the 0.6 s stale time
        assert values['state'] == 'stale' and int(values['stale_events']) == 1
        assert values['supply_in_use_V'].startswith('16, ')
        assert status.level == DiagnosticStatus.WARN
        # the watchdog (no command since) sends neutral pulses
        assert all(np.all(np.array(m.effort) == 1500.0)
                   for m in probe.all('/fuzz/thrusters/cmd_pwm'))
        finite_outputs_ns(probe, '/fuzz')
        assert node.proc.poll() is None, node.output()
    finally:
        assert node.stop() == 0, node.output()
    assert 'Traceback' not in node.output()


def finite_outputs_ns(probe, ns) -> None:
    for topic in ('thrusters/cmd_voltage', 'thrusters/cmd_pwm'):
        msgs = probe.all(f'{ns}/{topic}')
        assert msgs or topic.endswith('pwm')
        for m in msgs:
            assert all(math.isfinite(v) for v in m.effort), (topic, m)
    for m in probe.all(f'{ns}/thrusters/cmd_pwm'):
        assert all(1100.0 <= v <= 1900.0 for v in m.effort)
    for topic in ('allocation/achieved_wrench', 'allocation/shortfall'):
        for m in probe.all(f'{ns}/{topic}'):
            assert all(math.isfinite(v) for v in wrench_values(m))


def test_closed_loop_on_a_sagging_battery(ros, tmp_path):
    """With compensation the estimate is within 3 % + 2 N of every attainable
    step while the battery runs down; without, the error is measured beside it."""
    listeners = []
    rows, codes = supply_demo.run_nodes(str(HEAVY), step_time=1.4, listener_out=listeners)
    supply_demo.print_table(rows)
    plot = tmp_path / 'sag.png'
    assert supply_demo.write_plot(listeners[0], plot) == f'plot written to {plot}'
    assert plot.stat().st_size > 10000
    assert codes == {'compensated': [0, 0, 0], 'uncompensated': [0, 0, 0]}
    volts = [r['compensated']['battery_V'] for r in rows]
    assert volts[0] > 15.5 and min(volts) < 13.8  # it sagged over the run
    attainable = [r for r in rows if r['compensated']['attainable']]
    assert len(attainable) >= 7
    for r in attainable:
        assert r['compensated']['within'], r
    # without compensation the same steps miss by more, once the battery has sagged
    misses = [max(abs(e) / max(abs(c), 1.0)
                  for e, c in zip(r['uncompensated']['error'], r['command']))
              for r in attainable]
    assert max(misses) > 0.08
