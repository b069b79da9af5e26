"""Battery model (battery.py) and its battery.* parameters."""

import math

import pytest

from sauvim_thrusters.plant.battery import Battery
from sauvim_thrusters.vehicle.config import BatteryConfig, ConfigError, load_config
from support import CONFIG


def test_open_circuit_voltage_follows_the_curve_as_charge_is_used():
    b = Battery(BatteryConfig(capacity=10.0, ocv_curve=(16.8, 15.0, 13.0),
                              internal_resistance=0.0))
    assert b.voltage() == 16.8 and b.state_of_charge == 1.0
    b.draw(10.0, 1800.0)  # 5 Ah: half way
    assert b.voltage() == pytest.approx(15.0) and b.charge == pytest.approx(5.0)
    b.draw(10.0, 900.0)  # 2.5 Ah more: between the last two points
    assert b.voltage() == pytest.approx(14.0) and b.state_of_charge == pytest.approx(0.25)
    b.draw(10.0, 3600.0)  # past empty: held at the last voltage, charge 0
    assert b.voltage() == pytest.approx(13.0) and b.charge == 0.0 and b.state_of_charge == 0.0


def test_voltage_sags_with_current_and_recovers():
    b = Battery(BatteryConfig(internal_resistance=0.03))
    b.draw(100.0, 0.001)
    assert b.voltage() == pytest.approx(b.open_circuit_voltage() - 3.0)
    assert b.voltage(0.0) == pytest.approx(b.open_circuit_voltage())
    b.draw(-50.0, 1.0)  # regeneration charges it back, never above full
    assert b.charge <= b.capacity and b.voltage() > b.open_circuit_voltage()
    b.draw(1e6, 0.001)
    assert b.voltage() == 0.0  # never negative
    b.draw(math.nan, 1.0)  # a broken value neither drains nor poisons it
    assert math.isfinite(b.voltage()) and math.isfinite(b.charge)


def test_initial_charge_and_fixed_supply():
    b = Battery(BatteryConfig(initial_charge=0.5))
    assert b.state_of_charge == pytest.approx(0.5)
    assert b.voltage() == pytest.approx(15.28)  # the 4S curve half way
    fixed = Battery(BatteryConfig(fixed_voltage=12.0))
    fixed.draw(200.0, 3600.0)
    assert fixed.voltage() == 12.0 and fixed.state_of_charge == pytest.approx(1.0)


@pytest.mark.parametrize('key, value, match', [
    ('battery.capacity', 0.0, '> 0'),
    ('battery.ocv_curve', [16.8], 'at least 2'),
    ('battery.ocv_curve', [13.0, 16.8], 'must not rise'),
    ('battery.ocv_curve', [16.8, 'x'], 'must be a number'),
    ('battery.internal_resistance', -0.01, '>= 0'),
    ('battery.initial_charge', 1.5, '<= 1'),
    ('battery.fixed_voltage', math.inf, 'finite'),
    ('battery.cells', 2.5, 'integer'),
    ('battery.publish_rate', 0.0, '>= 0.1'),
])
def test_bad_battery_parameters_name_the_key(key, value, match):
    cfg = load_config(str(CONFIG))
    with pytest.raises(ConfigError, match=match) as err:
        cfg.with_values({key: value})
    assert err.value.param == key
