"""Property tests (hypothesis) of the pure core: random geometries, models and inputs,
including extreme, subnormal, huge and NaN values."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sauvim_thrusters.allocation.allocator import make_allocator, thrust_bounds
from sauvim_thrusters.vehicle.config import ConfigError, SystemConfig, load_config
from sauvim_thrusters.estimation.wrench import WrenchEstimator
from sauvim_thrusters.vehicle.geometry import AXES
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import CONFIG

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
anything = st.one_of(finite, st.just(float('nan')), st.just(float('inf')),
                     st.just(-float('inf')), st.just(5e-324), st.just(1e308), st.just(-1e308))


@st.composite
def vehicles(draw):
    """A random but valid vehicle: 6-10 thrusters, random poses and models."""
    n = draw(st.integers(6, 10))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    names = [f't{i}' for i in range(n)]
    p = {'thruster_names': names, 'center_of_mass': list(rng.normal(0, 0.2, 3))}
    for name in names:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        slope_f = float(rng.uniform(2, 40))
        slope_r = float(rng.uniform(1, 20))
        dz_f = float(rng.uniform(0, 1.5))
        dz_r = float(rng.uniform(0, 1.5))
        offset = float(rng.uniform(-0.3, 0.3))
        p.update({
            f'thrusters.{name}.position': list(rng.uniform(-3, 3, 3)),
            f'thrusters.{name}.direction': list(d),
            f'thrusters.{name}.forward_slope': slope_f,
            f'thrusters.{name}.reverse_slope': slope_r,
            f'thrusters.{name}.forward_deadzone': dz_f,
            f'thrusters.{name}.reverse_deadzone': dz_r,
            f'thrusters.{name}.voltage_offset': offset,
            # bounds chosen so the voltage at full thrust is inside +/-10 V
            f'thrusters.{name}.max_forward_thrust': slope_f * (9.5 - dz_f - offset) *
            float(rng.uniform(0.2, 1.0)),
            f'thrusters.{name}.max_reverse_thrust': slope_r * (9.5 - dz_r + offset) *
            float(rng.uniform(0.2, 1.0)),
            f'thrusters.{name}.forward_thrust_coeff': float(rng.uniform(1e-3, 0.05)),
            f'thrusters.{name}.reverse_thrust_coeff': float(rng.uniform(1e-3, 0.05)),
        })
    try:
        return SystemConfig.from_parameters(p)
    except ConfigError:
        assume(False)


wrenches = st.lists(anything, min_size=6, max_size=6)


@SETTINGS
@given(cfg=vehicles(), wrench=st.lists(finite.filter(lambda x: abs(x) < 1e6), min_size=6,
                                       max_size=6))
def test_allocation_outputs_are_finite_within_bounds_and_voltages_within_10v(cfg, wrench):
    thrust = make_allocator(cfg).allocate(np.array(wrench)).thrust
    lower, upper = thrust_bounds(cfg)
    assert np.all(np.isfinite(thrust))
    assert np.all(thrust >= lower - 1e-9) and np.all(thrust <= upper + 1e-9)
    v = ThrusterModels.from_config(cfg).thrust_to_voltage(thrust)
    assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= 10.0)


@SETTINGS
@given(cfg=vehicles(), thrust_fraction=st.lists(st.floats(-1, 1), min_size=10, max_size=10))
def test_thrust_voltage_thrust_round_trip_outside_the_dead_zone(cfg, thrust_fraction):
    m = ThrusterModels.from_config(cfg)
    n = len(cfg.names)
    f = np.array(thrust_fraction[:n])
    t = np.where(f >= 0, f * m.max_forward_thrust, f * m.max_reverse_thrust)
    np.testing.assert_allclose(m.voltage_to_thrust(m.thrust_to_voltage(t)), t,
                               rtol=1e-9, atol=1e-9)


@SETTINGS
@given(v=st.lists(anything, min_size=8, max_size=8))
def test_voltage_model_never_leaves_10v_nor_returns_nan_for_finite_input(v):
    m = ThrusterModels.from_config(load_config(str(CONFIG)))
    t = np.nan_to_num(np.array(v), nan=0.0, posinf=1e300, neginf=-1e300)
    out = m.thrust_to_voltage(t)
    assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= 10.0)


@SETTINGS
@given(cfg=vehicles(), wrench=st.lists(st.floats(-500, 500), min_size=6, max_size=6))
def test_estimate_of_an_allocation_equals_the_achieved_wrench_for_noise_free_speeds(cfg,
                                                                                     wrench):
    result = make_allocator(cfg).allocate(np.array(wrench))
    models = ThrusterModels.from_config(cfg)
    speeds = models.speed_from_thrust(result.thrust)  # what a perfect Hall sensor reads
    est = WrenchEstimator(cfg)
    np.testing.assert_allclose(est.wrench(est.thrusts(speeds)), result.achieved,
                               rtol=1e-9, atol=1e-6)


@SETTINGS
@given(params=st.fixed_dictionaries({
    'center_of_mass': st.lists(anything, min_size=0, max_size=4),
    'command_timeout': anything,
    'allocation.axis_weights': st.lists(anything, min_size=0, max_size=7),
}))
def test_config_validation_either_accepts_or_names_the_field(params):
    base = load_config(str(CONFIG))
    try:
        cfg = base.with_values(params)
    except ConfigError as err:
        assert err.param in params or err.param == 'thrusters'
        return
    assert np.all(np.isfinite(cfg.center_of_mass))
    assert len(cfg.axis_weights) == len(AXES)


@pytest.mark.parametrize('bad', [[float('nan')] * 6, [float('inf'), 0, 0, 0, 0, 0], [1e308] * 6,
                                 [-1e308, 0, 1e308, 0, 0, 0], [5e-324] * 6])
def test_allocator_never_returns_non_finite_thrust_for_extreme_inputs(bad):
    cfg = load_config(str(CONFIG))
    lower, upper = thrust_bounds(cfg)
    try:
        out = make_allocator(cfg).allocate(np.array(bad))
    except ValueError:
        assert not np.all(np.isfinite(bad))  # only non-finite input may be refused
        return
    assert np.all(np.isfinite(out.thrust)) and np.all(np.isfinite(out.achieved))
    assert np.all(out.thrust >= lower - 1e-9) and np.all(out.thrust <= upper + 1e-9)
