"""ESC plant (esc_plant.py), its identification from the T200 tables, and the simulation."""

import importlib.util
import math
from dataclasses import replace

import numpy as np
import pytest

from sauvim_thrusters.plant.battery import Battery
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table
from sauvim_thrusters.vehicle.config import BatteryConfig, ConfigError, load_config
from sauvim_thrusters.vehicle.param_schema import thruster_param
from sauvim_thrusters.plant.esc_plant import EscPlants
from sauvim_thrusters.plant.simulation import Fault, ThrusterSimulation
from support import HEAVY, ROOT, THRUSTER_DATA as DATA

SUPPLIES = (10, 12, 16, 20)


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(HEAVY), 'thruster_driver_node')


@pytest.fixture(scope='module')
def plant(cfg):
    return cfg.thrusters[0].plant


@pytest.fixture(scope='module')
def identify():
    spec = importlib.util.spec_from_file_location(
        'identify_esc_plant', ROOT / 'scripts' / 'identify_esc_plant.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def tables():
    if not DATA.is_dir():
        pytest.skip(f'no shared T200 tables at {DATA}')
    return [read_bluerobotics_table(DATA / f'T200_{v}V.csv') for v in SUPPLIES]


def test_steady_state_reproduces_the_t200_tables(identify, plant, tables):
    """The configured plant, swept at each supply, within 5 % (max) and 2 % (rms) of max
    thrust, both directions."""
    for t in tables:
        for side, e in identify.sweep_errors(plant, t).items():
            assert e['max_pct'] <= 5.0 and e['rms_pct'] <= 2.0, (t.supply_voltage, side, e)
            assert e['current_rms_A'] <= 2.0, (t.supply_voltage, side, e)


def test_identification_is_reproducible_and_predicts_a_held_out_supply(identify, plant,
                                                                       tables):
    fitted = identify.identify(tables)
    assert fitted.back_emf_constant == pytest.approx(plant.back_emf_constant, rel=1e-4)
    assert fitted.forward_duty == pytest.approx(plant.forward_duty, abs=1e-5)
    held = identify.identify([tables[0], tables[2], tables[3]])  # 12 V left out
    for side, e in identify.sweep_errors(held, tables[1]).items():
        assert e['max_pct'] <= 5.0 and e['rms_pct'] <= 2.0, (side, e)


def test_thrust_from_speed_is_supply_independent_and_rises_faster_than_w2(plant, tables):
    esc = EscPlants((plant,))
    for t in tables:
        w = t.speed_rad_s
        scale = np.abs(t.thrust_n).max()
        assert np.max(np.abs(esc.thrust(w) - t.thrust_n)) <= 0.05 * scale
    w = np.array([100.0, 400.0])
    ratio = esc.thrust(w) / w ** 2
    assert 1.05 < ratio[1] / ratio[0] < 1.2  # T/w^2 rises about 10 % over the range


def test_duty_dead_band_monotone_and_full_throttle(plant):
    esc = EscPlants((plant,) * 401)
    u = np.linspace(-10.0, 10.0, 401)
    for supply in (9.0, 10.0, 14.0, 16.8, 20.0, 25.0):  # held outside the tables' supplies
        d = esc.duty(u, supply)
        assert np.all((d >= 0.0) & (d <= 1.0))
        assert np.all(d[np.abs(u) < min(plant.forward_deadband, plant.reverse_deadband)] == 0)
        fwd = d[u > 0]
        assert np.all(np.diff(fwd) >= 0.0) and np.all(np.diff(d[u < 0]) <= 0.0)
    np.testing.assert_array_equal(esc.duty(np.array([np.nan] * 401), 16.0), 0.0)


def test_dynamic_simulation_settles_on_the_steady_state_and_drains_the_battery(cfg):
    battery = Battery(cfg.battery)
    sim = ThrusterSimulation(cfg.require_plants(), seed=1, battery=battery)
    u = np.linspace(-10.0, 10.0, sim.n)
    sim.set_voltage(u)
    sim.step(1500)
    w, thrust, current = sim.esc.steady_state(u, battery.voltage())
    np.testing.assert_allclose(sim.speed, w, rtol=1e-3, atol=0.05)
    np.testing.assert_allclose(sim.current, current, rtol=1e-3, atol=0.01)
    # the telemetry: quantised to 100 eRPM of a 7 pole-pair motor
    quantum = 100.0 / 7 * 2 * math.pi / 60
    np.testing.assert_allclose(sim.measured_speed / quantum,
                               np.round(sim.measured_speed / quantum), atol=1e-9)
    assert np.all(np.abs(sim.measured_speed - sim.speed) <= quantum)
    assert battery.current == pytest.approx(sim.current.sum())
    assert battery.voltage() < cfg.battery.ocv_curve[0] - 1.0  # it sags under ~70 A
    assert battery.charge < battery.capacity


def test_lower_supply_gives_less_thrust_at_the_same_input(plant):
    esc = EscPlants((plant,) * 3)
    u = np.array([-10.0, 5.0, 10.0])
    _, low, _ = esc.steady_state(u, 13.0)
    _, high, _ = esc.steady_state(u, 16.8)
    assert np.all(np.abs(low) < np.abs(high))


@pytest.mark.parametrize('kind, value', [('stuck', 1.0), ('efficiency', 0.5),
                                         ('hall_dead', 1.0), ('hall_frozen', 1.0),
                                         ('reversed', 1.0), ('current_limit', 0.5)])
def test_fault_kinds_work_on_esc_thrusters(cfg, kind, value):
    def run(fault):
        sim = ThrusterSimulation(cfg.require_plants(), seed=2,
                                 supply_voltage=16.0)
        sim.set_voltage(np.full(sim.n, 6.0))
        sim.step(300)
        sim.set_fault(0, fault)
        sim.set_voltage(np.full(sim.n, 8.0))
        sim.step(800)
        return sim
    healthy, faulty = run(Fault()), run(Fault(kind, value))
    w, t, m = healthy.speed[0], healthy.thrust[0], healthy.measured_speed[0]
    if kind == 'stuck':
        assert faulty.speed[0] == 0.0 and faulty.thrust[0] == 0.0 and faulty.current[0] == 0.0
    elif kind == 'efficiency':
        assert 0.3 * w < faulty.speed[0] < 0.95 * w and faulty.thrust[0] < 0.9 * t
    elif kind == 'hall_dead':
        assert faulty.measured_speed[0] == 0.0 and faulty.speed[0] == pytest.approx(w)
    elif kind == 'hall_frozen':
        assert faulty.measured_speed[0] < 0.95 * m and faulty.speed[0] == pytest.approx(w)
    elif kind == 'reversed':
        assert faulty.speed[0] == pytest.approx(-w, rel=0.3) and faulty.thrust[0] < 0.0
        assert faulty.current[0] > 0.0  # it still draws from the supply
    elif kind == 'current_limit':
        assert faulty.speed[0] < 0.9 * w
    np.testing.assert_allclose(faulty.speed[1:], healthy.speed[1:])


def test_brake_stops_an_esc_rotor_faster_than_coasting(cfg):
    def stop(brake):
        sim = ThrusterSimulation(cfg.require_plants(), seed=0, supply_voltage=16.0)
        sim.set_voltage(np.full(sim.n, 10.0))
        sim.step(500)
        sim.set_voltage(np.zeros(sim.n))
        sim.set_brake(brake)
        sim.step(200)
        return sim.speed[0]
    assert 0.0 <= stop(True) < 0.5 * stop(False)


def test_esc_plants_need_a_supply(cfg):
    with pytest.raises(ValueError, match='battery or a supply_voltage'):
        ThrusterSimulation(cfg.require_plants())


@pytest.mark.parametrize('field, value, match', [
    ('duty_supplies', [16.0, 12.0], 'increasing'),
    ('forward_duty', [0.1, 0.2, 0.3], 'same number'),
    ('reverse_duty', [0.5, 0.4] * 8, 'must not decrease'),
    ('forward_duty', [1.5] * 8, '<= 1'),
    ('back_emf_constant', 0.0, '> 0'),
    ('forward_load_torque', [0.0, 0.0], 'must not be all zero'),
    ('kind', 'magic', 'not one of'),
])
def test_bad_esc_plant_parameters_name_the_key(cfg, field, value, match):
    small = {thruster_param('front_port', 'sim.duty_supplies'): [12.0, 16.0],
             thruster_param('front_port', 'sim.forward_duty'): [0.0, 0.5, 0.0, 0.5],
             thruster_param('front_port', 'sim.reverse_duty'): [0.0, 0.5, 0.0, 0.5]}
    key = thruster_param('front_port', 'sim.' + field)
    with pytest.raises(ConfigError, match=match) as err:
        cfg.with_values({**small, key: value})
    assert err.value.param == key


def test_config_round_trip_keeps_the_esc_plant(cfg):
    again = cfg.with_values({})
    assert again.thrusters[0].plant == cfg.thrusters[0].plant
    assert replace(cfg.battery) == again.battery


def test_battery_defaults_are_a_4s_li_ion():
    b = BatteryConfig()
    assert b.ocv_curve[0] == 16.8 and b.ocv_curve[-1] == 13.0 and b.cells == 4
