"""Topic-level test of thruster_driver_node with ESC thrusters (config/bluerov2_heavy.yaml):
battery_state from the simulated battery, ESC-telemetry shaft speeds, a fault on one."""

import math
import time

import numpy as np
import pytest
from sensor_msgs.msg import BatteryState, JointState

from sauvim_thrusters.vehicle.config import load_config
from support import NodeProcess, wait_until
from support import HEAVY

CFG = load_config(str(HEAVY), 'thruster_driver_node')
NAMES = list(CFG.names)
VOLTS = np.array([8.0, -8.0, 6.0, -6.0, 9.0, -9.0, 7.0, 5.0])


@pytest.fixture(scope='module')
def driver(ros):
    node = NodeProcess('thruster_driver_node', params_file=HEAVY, params={
        'faults.rear_port.kind': 'stuck', 'battery.publish_rate': 20.0})
    yield node
    node.stop()


def finite(msg: BatteryState) -> bool:
    values = (msg.voltage, msg.current, msg.charge, msg.capacity, msg.percentage,
              *msg.cell_voltage)
    return all(math.isfinite(v) for v in values)


def test_battery_state_and_esc_speeds(driver, probe):
    probe.subscribe(BatteryState, 'battery_state')
    probe.subscribe(JointState, 'thrusters/shaft_speed')
    pub = probe.publisher(JointState, 'thrusters/cmd_voltage')
    idle = probe.wait_for('battery_state', timeout=15.0)
    assert idle is not None, driver.output()
    assert finite(idle) and idle.voltage == pytest.approx(16.8, abs=0.05)
    assert idle.capacity == 18.0 and idle.percentage == pytest.approx(1.0, abs=1e-3)
    assert len(idle.cell_voltage) == 4 and idle.present
    assert idle.power_supply_technology == BatteryState.POWER_SUPPLY_TECHNOLOGY_LION
    assert idle.header.frame_id == CFG.frame_id
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        pub.publish(JointState(name=NAMES, effort=[float(v) for v in VOLTS]))
        time.sleep(0.02)
    t_loaded = time.monotonic()
    assert wait_until(lambda: probe.last('battery_state').current < -20.0, 3.0)
    loaded = probe.wait_for('battery_state', since=t_loaded, timeout=3.0)
    speeds = probe.last('thrusters/shaft_speed')
    for m in probe.all('battery_state'):
        assert finite(m)
    # under ~60 A the 30 mOhm battery sags by about 2 V; BatteryState current < 0 discharging
    assert 12.0 < loaded.voltage < idle.voltage - 0.5
    assert loaded.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    assert loaded.charge < idle.charge
    assert list(speeds.name) == NAMES and all(math.isfinite(v) for v in speeds.velocity)
    w = np.array(speeds.velocity)
    stuck = NAMES.index('rear_port')
    assert w[stuck] == 0.0  # the injected fault
    turning = np.arange(len(NAMES)) != stuck
    assert np.all(np.sign(w[turning]) == np.sign(VOLTS[turning]))
    assert np.all(np.abs(w[turning]) > 150.0)
    np.testing.assert_allclose(speeds.effort, VOLTS)  # the applied ESC inputs
