"""The attainable wrench (largest pure force/torque per axis and sign within the thrust
bounds) against an independent LP solve by scipy.optimize.linprog (HiGHS), on SAUVIM and
BlueROV2 Heavy: all thrusters, a thruster failed, a derated one, at a low battery."""

import numpy as np
import pytest

from sauvim_thrusters.allocation.allocator import make_allocator, thrust_bounds
from sauvim_thrusters.allocation.wrench_limits import wrench_limits
from sauvim_thrusters.models.thruster_model import ThrusterModels
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, HEAVY, linprog_limits

VEHICLES = {'sauvim': load_config(str(CONFIG)), 'bluerov2_heavy': load_config(str(HEAVY))}
LOW_BATTERY = 13.0  # V: a 4S pack nearly empty, under load


def cases(cfg):
    n = len(cfg.names)
    yield 'all', np.ones(n)
    yield 'first failed', np.r_[0.0, np.ones(n - 1)]
    yield 'one failed, one derated', np.r_[1.0, 1.0, 0.0, 0.4, np.ones(n - 4)]


@pytest.mark.parametrize('vehicle', sorted(VEHICLES))
def test_limits_equal_linprog(vehicle):
    cfg = VEHICLES[vehicle]
    for label, capacity in cases(cfg):
        lower, upper = thrust_bounds(cfg, capacity)
        limits = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, lower, upper)
        maximum, minimum = linprog_limits(cfg, lower, upper)
        np.testing.assert_allclose(limits.maximum, maximum, rtol=1e-6, atol=1e-9, err_msg=label)
        np.testing.assert_allclose(limits.minimum, minimum, rtol=1e-6, atol=1e-9, err_msg=label)
        assert np.all(limits.maximum > 0) and np.all(limits.minimum < 0), label


def test_heavy_at_a_low_battery_with_a_thruster_failed():
    cfg = VEHICLES['bluerov2_heavy']
    models = ThrusterModels.from_config(cfg)
    models.set_supply_voltage(np.full(len(cfg.names), LOW_BATTERY))
    reverse, forward = models.thrust_limits()
    capacity = np.r_[1.0, 1.0, 1.0, 0.0, np.ones(4)]
    lower, upper = -reverse * capacity, forward * capacity
    limits = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, lower, upper)
    maximum, minimum = linprog_limits(cfg, lower, upper)
    np.testing.assert_allclose(limits.maximum, maximum, rtol=1e-6)
    np.testing.assert_allclose(limits.minimum, minimum, rtol=1e-6)
    nominal = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index,
                            *thrust_bounds(cfg, capacity))
    assert np.all(limits.maximum < nominal.maximum)  # less thrust on a low supply


@pytest.mark.parametrize('vehicle', sorted(VEHICLES))
def test_the_allocator_reaches_each_limit_and_not_beyond(vehicle):
    cfg = VEHICLES[vehicle]
    capacity = np.r_[0.0, np.ones(len(cfg.names) - 1)]
    lower, upper = thrust_bounds(cfg, capacity)
    limits = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, lower, upper)
    allocator = make_allocator(cfg, capacity)
    for axis in cfg.geometry.axis_index:
        for value in (limits.maximum[axis], limits.minimum[axis]):
            wrench = np.zeros(6)
            wrench[axis] = value * (1 - 1e-7)
            assert not allocator.allocate(wrench).saturated, (axis, value)
            wrench[axis] = value * 1.001
            assert allocator.allocate(wrench).saturated, (axis, value)


def test_uncontrolled_axes_and_no_thrusters_give_zero():
    cfg = load_config(str(CONFIG)).with_values(
        {'controlled_axes': ['surge', 'sway', 'heave', 'yaw']})
    lower, upper = thrust_bounds(cfg)
    limits = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, lower, upper)
    assert limits.maximum[3] == limits.maximum[4] == limits.minimum[3] == 0.0
    assert limits.maximum[0] > 0.0
    n = len(cfg.names)
    none = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, np.zeros(n), np.zeros(n))
    assert not none.maximum.any() and not none.minimum.any()
