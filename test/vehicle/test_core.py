"""Unit tests of the pure core: config validation, TCM geometry, thruster models, simulation."""

import math

import numpy as np
import pytest

from sauvim_thrusters.vehicle.config import (ConfigError, SystemConfig, load_config,
                                             replace_thruster)
from sauvim_thrusters.vehicle.params_file import flatten, read_params_file
from sauvim_thrusters.vehicle.geometry import (AXES, Geometry, GeometryError,
                                               thruster_configuration_matrix)
from sauvim_thrusters.plant.simulation import Fault, ThrusterSimulation
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import CONFIG


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(CONFIG))


@pytest.fixture(scope='module')
def params():
    return read_params_file(str(CONFIG))


# --- geometry (Eq. 4-9) -------------------------------------------------------------------

def test_tcm_columns_are_direction_and_moment_about_the_centre_of_mass():
    positions = np.array([[1.0, 2.0, 3.0]])
    directions = np.array([[0.0, 0.0, 1.0]])
    com = np.array([0.5, 0.5, 0.5])
    column = thruster_configuration_matrix(positions, directions, com)[:, 0]
    np.testing.assert_allclose(column[:3], [0, 0, 1])
    np.testing.assert_allclose(column[3:], np.cross([0.5, 1.5, 2.5], [0, 0, 1]))


def test_sauvim_tcm_has_rank_six_and_a_two_dimensional_nullspace(cfg):
    g = cfg.geometry
    assert g.matrix.shape == (6, 8)
    assert np.linalg.matrix_rank(g.matrix) == 6
    assert g.nullspace_basis.shape == (8, 2)
    np.testing.assert_allclose(g.matrix @ g.nullspace_basis, 0, atol=1e-12)
    np.testing.assert_allclose(g.matrix @ g.nullspace_projector, 0, atol=1e-12)  # A(I - A#A) = 0
    np.testing.assert_allclose(g.matrix @ g.pinv, np.eye(6), atol=1e-12)


def test_horizontal_thrusters_below_the_centre_of_mass_couple_surge_into_pitch(cfg):
    a = cfg.geometry.full
    surge = cfg.names.index('surge_port')
    sway = cfg.names.index('sway_bow')
    assert a[AXES.index('pitch'), surge] != 0.0
    assert a[AXES.index('roll'), sway] != 0.0


def test_general_solution_adds_nullspace_without_changing_the_wrench(cfg):
    g = cfg.geometry
    b = np.array([100.0, -20.0, 30.0, 5.0, -8.0, 12.0])
    t_particular = g.particular_solution(b)
    z = np.random.default_rng(1).normal(size=8) * 50
    t = t_particular + g.nullspace_projector @ z  # Eq. 9
    np.testing.assert_allclose(g.wrench(t), b, atol=1e-9)
    assert np.linalg.norm(t_particular) < np.linalg.norm(t)  # Eq. 6: minimum norm


def test_geometry_that_cannot_span_names_the_uncontrollable_direction():
    positions = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    directions = np.array([[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    with pytest.raises(GeometryError, match='roll'):
        Geometry(positions, directions, np.zeros(3))
    # the same vehicle is fine when it does not claim to control roll, pitch and yaw
    Geometry(positions, directions, np.zeros(3), ('surge', 'sway', 'heave'))


def test_controlled_axes_select_rows(params):
    p = dict(params, controlled_axes=['yaw', 'surge'])
    c = SystemConfig.from_parameters(p)
    assert c.controlled_axes == ('surge', 'yaw')  # canonical order
    assert c.geometry.matrix.shape == (2, 8)


# --- configuration ------------------------------------------------------------------------

def test_default_config_round_trips_through_parameters(cfg):
    again = SystemConfig.from_parameters(cfg.to_parameters())
    assert again == cfg


def test_flatten_matches_ros_dotted_names():
    assert flatten({'a': {'b': {'c': 1}}, 'd': 2}) == {'a.b.c': 1, 'd': 2}


@pytest.mark.parametrize('key, value, message', [
    ('thrusters.sway_bow.direction', [0.0, 0.0, 0.0], 'zero vector'),
    ('thrusters.sway_bow.direction', [0.0, 0.5, 0.0], 'not a unit vector'),
    ('thrusters.sway_bow.forward_slope', -1.0, 'must be > 0'),
    ('thrusters.sway_bow.forward_slope', 0.0, 'must be > 0'),
    ('thrusters.sway_bow.max_reverse_thrust', 0.0, 'must be > 0'),
    ('thrusters.sway_bow.max_forward_thrust', 500.0, 'amplifier input stops at 10'),
    ('thrusters.sway_bow.position', [1.0, 2.0], 'must have 3 elements'),
    ('thrusters.sway_bow.position', [1.0, float('nan'), 0.0], 'must be finite'),
    ('thrusters.sway_bow.capacity', 1.5, 'must be <= 1'),
    ('center_of_mass', 'up', 'list of numbers'),
    ('command_timeout', 0.0, 'must be >= 0.01'),
    ('controlled_axes', ['surge', 'swoop'], 'unknown value'),
    ('allocation.objective', 'fastest', 'not one of'),
    ('thruster_names', ['a', 'a'], 'duplicate'),
])
def test_invalid_values_name_the_parameter(params, key, value, message):
    with pytest.raises(ConfigError, match=message) as err:
        SystemConfig.from_parameters(dict(params, **{key: value}))
    assert err.value.param in (key, 'thruster_names') or key.startswith(err.value.param)


def test_missing_thruster_field_is_named(params):
    p = dict(params)
    del p['thrusters.heave_bow_port.forward_slope']
    with pytest.raises(ConfigError) as err:
        SystemConfig.from_parameters(p)
    assert err.value.param == 'thrusters.heave_bow_port.forward_slope'
    assert 'required' in str(err.value)


def test_rank_deficient_layout_is_refused(params):
    # every vertical thruster on the centre line: roll becomes uncontrollable
    p = dict(params)
    for name in ('heave_bow_port', 'heave_bow_stbd', 'heave_stern_port', 'heave_stern_stbd'):
        x = p[f'thrusters.{name}.position'][0]
        p[f'thrusters.{name}.position'] = [x, 0.0, 0.1]
    for name in ('sway_bow', 'sway_stern'):
        p[f'thrusters.{name}.position'] = [p[f'thrusters.{name}.position'][0], 0.0, 0.1]
    with pytest.raises(ConfigError, match='uncontrollable direction.*roll'):
        SystemConfig.from_parameters(p)


def test_partial_plant_is_an_error_and_missing_plant_is_allowed(params):
    p = {k: v for k, v in params.items() if '.sim.' not in k}
    cfg = SystemConfig.from_parameters(p)  # the allocator and estimator need no plant
    with pytest.raises(ConfigError, match='thruster_driver_node'):
        cfg.require_plants()
    p['thrusters.sway_bow.sim.amplifier_gain'] = 1.0
    with pytest.raises(ConfigError, match=r'sway_bow\.sim\.'):
        SystemConfig.from_parameters(p)


def test_yaml_errors_name_the_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters: [1, 2\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        read_params_file(str(bad))
    unsafe = tmp_path / 'unsafe.yaml'
    unsafe.write_text('/**:\n  ros__parameters:\n'
                      '    x: !!python/object/apply:os.system ["true"]\n')
    with pytest.raises(ConfigError):
        read_params_file(str(unsafe))


# --- thruster models (Fig. 5, Fig. 6) -----------------------------------------------------

def test_pair_of_linear_equations(cfg):
    m = ThrusterModels.from_config(cfg)
    t = np.array([100.0, -30.0, 0.0, 50.0, -20.0, 10.0, -5.0, 0.0])
    v = m.thrust_to_voltage(t)
    expected = np.where(t > 0, m.forward_deadzone + t / m.forward_slope,
                        np.where(t < 0, -m.reverse_deadzone + t / m.reverse_slope, 0.0))
    np.testing.assert_allclose(v, expected + m.voltage_offset)
    np.testing.assert_allclose(m.voltage_to_thrust(v), t, atol=1e-9)


def test_voltage_stays_within_the_amplifier_range_at_the_limits(cfg):
    m = ThrusterModels.from_config(cfg)
    assert np.all(np.abs(m.thrust_to_voltage(m.max_forward_thrust)) <= 10.0)
    assert np.all(np.abs(m.thrust_to_voltage(-m.max_reverse_thrust)) <= 10.0)
    assert np.all(np.abs(m.thrust_to_voltage(np.full(8, 1e9))) <= 10.0)


def test_thrust_is_k_w_abs_w_with_forward_and_reverse_coefficients(cfg):
    m = ThrusterModels.from_config(cfg)
    w = np.array([50.0, -50.0, 0.0, 10.0, -10.0, 80.0, -80.0, 1.0])
    t = m.thrust_from_speed(w)
    k = np.where(w >= 0, m.forward_thrust_coeff, m.reverse_thrust_coeff)
    np.testing.assert_allclose(t, k * w * np.abs(w))
    np.testing.assert_allclose(m.speed_from_thrust(t), w, atol=1e-9)


def test_voltage_offset_is_added(params):
    # full thrust sits at +10 V exactly: an offset needs a little headroom
    with pytest.raises(ConfigError, match='max_forward_thrust'):
        SystemConfig.from_parameters(dict(params, **{'thrusters.sway_bow.voltage_offset': 0.2}))
    c = SystemConfig.from_parameters(dict(params, **{'thrusters.sway_bow.voltage_offset': 0.2,
                                                     'thrusters.sway_bow.max_forward_thrust': 100.0}))
    m = ThrusterModels.from_config(c)
    i = c.names.index('sway_bow')
    assert m.thrust_to_voltage(np.zeros(8))[i] == pytest.approx(0.2)


# --- simulation: the physics the paper reports --------------------------------------------

def _settle(cfg, voltage, seconds=3.0, gain_scale=1.0):
    plants = cfg.require_plants()
    if gain_scale != 1.0:
        from dataclasses import replace
        plants = tuple(replace(p, amplifier_gain=p.amplifier_gain * gain_scale) for p in plants)
    sim = ThrusterSimulation(plants, step=1e-3, speed_window=0.05, seed=3)
    sim.set_voltage(voltage)
    sim.step(int(seconds / sim.dt))
    return sim


def test_closed_loop_steady_state_matches_the_allocator_model(cfg):
    m = ThrusterModels.from_config(cfg)
    t = np.array([200.0, -90.0, 60.0, -30.0, 20.0, -10.0, 90.0, -35.0])
    sim = _settle(cfg, m.thrust_to_voltage(t), seconds=5.0)
    np.testing.assert_allclose(sim.thrust, t, rtol=2e-3, atol=0.05)
    # the Hall measurement, converted by the estimator model, is close to the truth
    np.testing.assert_allclose(m.thrust_from_speed(sim.measured_speed), t, rtol=0.03, atol=0.5)


def test_dead_zone_shrinks_as_the_gain_grows(cfg):
    i = cfg.names.index('surge_port')
    plant = cfg.require_plants()[i]
    for scale in (0.55, 1.0, 2.2):
        dz = plant.friction_current / (plant.amplifier_gain * scale)
        below = _settle(cfg, np.full(8, dz * 0.95), 1.0, scale)
        above = _settle(cfg, np.full(8, dz * 1.2), 1.0, scale)
        assert below.thrust[i] == 0.0
        assert above.thrust[i] > 0.0


def test_forward_slope_about_twice_reverse_and_thrust_linear_in_w_squared(cfg):
    i = cfg.names.index('surge_port')
    v = np.array([2.0, 4.0, 6.0])
    fwd = [_settle(cfg, np.full(8, x)).thrust[i] for x in v]
    rev = [_settle(cfg, np.full(8, -x)).thrust[i] for x in v]
    fwd_slope = np.polyfit(v, fwd, 1)[0]
    rev_slope = np.polyfit(-v, rev, 1)[0]
    assert 1.8 < fwd_slope / rev_slope < 2.6
    # Fig. 6: the same thrust-speed curve whatever the gain
    for scale in (0.55, 2.2):
        sim = _settle(cfg, np.full(8, 3.0), 3.0, scale)
        w = sim.speed[i]
        assert sim.thrust[i] == pytest.approx(0.025 * w * abs(w), rel=1e-9)


def test_current_limit_caps_thrust(cfg):
    sim = _settle(cfg, np.full(8, 10.0), 1.0, gain_scale=2.2)
    plants = cfg.require_plants()
    np.testing.assert_allclose(np.abs(sim.current), [p.current_limit for p in plants])


def test_hall_speed_is_quantised_and_deterministic(cfg):
    a = _settle(cfg, np.full(8, 3.0), 1.0)
    b = _settle(cfg, np.full(8, 3.0), 1.0)
    np.testing.assert_array_equal(a.measured_speed, b.measured_speed)
    plant = cfg.require_plants()[0]
    resolution = 2 * math.pi / (plant.hall_pulses_per_rev * plant.gear_ratio * a.window)
    counts = a.measured_speed / resolution
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_faults(cfg):
    m = ThrusterModels.from_config(cfg)
    v = m.thrust_to_voltage(np.full(8, 30.0))
    healthy = _settle(cfg, v)
    for kind, value in (('stuck', 1.0), ('efficiency', 0.5), ('hall_dead', 1.0),
                        ('reversed', 1.0), ('current_limit', 0.1)):
        sim = ThrusterSimulation(cfg.require_plants(), seed=3)
        sim.set_fault(0, Fault(kind, value))
        sim.set_voltage(v)
        sim.step(3000)
        if kind == 'stuck':
            assert sim.thrust[0] == 0 and sim.measured_speed[0] == 0
        elif kind == 'efficiency':
            assert sim.thrust[0] == pytest.approx(0.5 * healthy.thrust[0], rel=0.02)
        elif kind == 'hall_dead':
            assert sim.measured_speed[0] == 0 and sim.thrust[0] > 20
        elif kind == 'reversed':
            assert sim.thrust[0] < -10 and sim.measured_speed[0] < 0
        else:
            assert 0 < sim.thrust[0] < healthy.thrust[0]
    with pytest.raises(ValueError):
        Fault('melted')


def test_replace_thruster_helper(cfg):
    c = replace_thruster(cfg, 'sway_bow', capacity=0.5)
    assert c.thrusters[cfg.names.index('sway_bow')].capacity == 0.5


def test_parameter_table_is_generated_from_the_schema():
    import importlib.util
    from support import ROOT
    spec = importlib.util.spec_from_file_location('param_table', ROOT / 'scripts' /
                                                  'param_table.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text = module.PAGE.read_text()
    assert module.page_with_table(text) == text, 'run python scripts/param_table.py --update'
