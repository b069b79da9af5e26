"""Unit and property tests of the constrained allocator (pure numpy + daqp).

Independent references: scipy's LP (linprog) says whether a wrench is attainable,
scipy's bounded least squares (lsq_linear, BVLS) gives the optimal wrench error,
and the KKT conditions certify the secondary objective.
"""

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog, lsq_linear

from sauvim_thrusters.allocation.allocator import (CLOSED_FORM, EXACT_POLISHED, EXACT_QP,
                                                   LEAST_SQUARES_QP, NO_THRUSTERS,
                                                   ConstrainedAllocator, deadband_count,
                                                   make_allocator, objective_weights,
                                                   thrust_bounds)
from sauvim_thrusters.allocation.baselines import (PseudoInverseClipAllocator,
                                                   PseudoInverseScalingAllocator)
from sauvim_thrusters.vehicle.config import load_config, replace_thruster
from sauvim_thrusters.vehicle.geometry import thruster_configuration_matrix
from support import CONFIG

BOUND_TOLERANCE = 1e-9
EXACT = 1e-6


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(CONFIG))


def attainability_margin(A, b, lower, upper):
    """Largest s with A T = b and T within [lower + s r, upper - s r], r the range (LP).

    > 0: attainable with margin; < 0: beyond the bounds; None: not even with s = -1.
    """
    n = A.shape[1]
    span = upper - lower
    c = np.zeros(n + 1)
    c[-1] = -1.0
    # T_i - s r_i >= lower_i  and  T_i + s r_i <= upper_i
    A_ub = np.vstack([np.hstack([-np.eye(n), span[:, None]]),
                      np.hstack([np.eye(n), span[:, None]])])
    b_ub = np.concatenate([-lower, upper])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=np.hstack([A, np.zeros((A.shape[0], 1))]),
                  b_eq=b, bounds=[(None, None)] * n + [(-1.0, 0.5)], method='highs')
    return res.x[-1] if res.status == 0 else None


def optimal_weighted_error(A, b, lower, upper, w):
    active = upper > lower  # BVLS needs lower < upper: leave disabled thrusters out
    if not np.any(active):
        return float(np.linalg.norm(w * b))
    A = A[:, active]
    res = lsq_linear(w[:, None] * A, w * b, bounds=(lower[active], upper[active]),
                     method='bvls', tol=1e-13, lsmr_tol=None)
    return float(np.linalg.norm(w * (A @ res.x - b)))


def kkt_violation(A, t, lower, upper, q, tol=1e-7):
    """How far t is from satisfying the KKT conditions of min sum q t^2, A t = b, bounds."""
    grad = 2.0 * q * t
    free = (t > lower + tol) & (t < upper - tol)
    lam, *_ = np.linalg.lstsq(A[:, free].T, grad[free], rcond=None)
    mu = grad - A.T @ lam  # bound multipliers: >= 0 at the lower bound, <= 0 at the upper
    at_lower = ~free & (t <= lower + tol)
    at_upper = ~free & ~at_lower
    scale = 1.0 + np.max(np.abs(grad))
    return max(float(np.max(np.abs(mu[free]), initial=0.0)),
               float(np.max(-mu[at_lower], initial=0.0)),
               float(np.max(mu[at_upper], initial=0.0))) / scale


def random_attainable(cfg, rng, count, capacity=None):
    lower, upper = thrust_bounds(cfg, capacity)
    return rng.uniform(lower, upper, size=(count, len(lower))) @ cfg.geometry.full.T


def test_attainable_wrenches_are_exact_within_bounds_and_optimal(cfg):
    allocator = make_allocator(cfg)
    lower, upper = thrust_bounds(cfg)
    A = cfg.geometry.matrix
    methods = set()
    for b in random_attainable(cfg, np.random.default_rng(1), 300):
        result = allocator.allocate(b)
        methods.add(result.method)
        assert np.max(np.abs(result.achieved - b)) <= EXACT
        assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
        assert np.all(result.thrust <= upper + BOUND_TOLERANCE)
        assert not result.saturated and np.all(result.shortfall == 0.0)
        assert kkt_violation(A, result.thrust, lower, upper, cfg.column('weight')) < 1e-6
    assert methods == {CLOSED_FORM, EXACT_QP}


def test_small_wrench_uses_the_weighted_pseudo_inverse(cfg):
    allocator = make_allocator(cfg)
    b = np.array([20.0, -5.0, 10.0, 1.0, -2.0, 3.0])
    result = allocator.allocate(b)
    assert result.method == CLOSED_FORM
    np.testing.assert_allclose(result.thrust, cfg.geometry.particular_solution(b), atol=1e-9)


def test_thruster_weight_shifts_thrust_to_the_cheaper_thruster(cfg):
    heavy = replace_thruster(cfg, 'surge_port', weight=4.0)
    b = np.array([100.0, 0, 0, 0, 0, 0])
    even = make_allocator(cfg).allocate(b)
    shifted = make_allocator(heavy).allocate(b)
    assert np.max(np.abs(shifted.achieved - b)) <= EXACT
    assert abs(shifted.thrust[0]) < abs(even.thrust[0])


def test_beyond_the_thrusters_the_weighted_error_is_optimal(cfg):
    allocator = make_allocator(cfg)
    lower, upper = thrust_bounds(cfg)
    rng = np.random.default_rng(2)
    A = cfg.geometry.matrix
    w = np.ones(6)
    ratios = []
    for b in random_attainable(cfg, rng, 100) * rng.uniform(1.5, 3.0, size=(100, 1)):
        result = allocator.allocate(b)
        assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
        assert np.all(result.thrust <= upper + BOUND_TOLERANCE)
        optimum = optimal_weighted_error(A, b, lower, upper, w)
        if optimum > 1e-3:
            assert result.saturated and result.method == LEAST_SQUARES_QP
            ratios.append(result.weighted_error / optimum)
            np.testing.assert_allclose(result.shortfall, b - result.achieved, atol=1e-12)
    assert ratios and max(ratios) <= 1 + 1e-6 and min(ratios) >= 1 - 1e-6


def test_axis_weights_serve_the_heavier_axis_first(cfg):
    # Each alone is attainable, together not: surge below the CoM needs heave thrusters
    # to hold pitch.
    b = np.array([480.0, 0.0, 400.0, 0.0, 0.0, 0.0])
    even = make_allocator(cfg).allocate(b)
    heave_first = make_allocator(cfg.with_values(
        {'allocation.axis_weights': [1.0, 1.0, 30.0, 1.0, 1.0, 1.0]})).allocate(b)
    assert even.saturated and heave_first.saturated
    assert abs(heave_first.shortfall[2]) < 0.01 * abs(even.shortfall[2])
    assert abs(heave_first.shortfall[0]) > 2 * abs(even.shortfall[0])


def test_min_power_prefers_forward_thrust_and_stays_exact(cfg):
    power_cfg = cfg.with_values({'allocation.objective': 'min_power'})
    forward, reverse = objective_weights(power_cfg)
    assert np.all(reverse > forward)  # reverse slopes are smaller
    minimum_thrust = make_allocator(cfg)
    minimum_power = make_allocator(power_cfg)

    def power(t):
        return float(np.sum(np.where(t > 0, forward, reverse) * t ** 2))
    for b in random_attainable(cfg, np.random.default_rng(3), 100):
        p = minimum_power.allocate(b)
        assert np.max(np.abs(p.achieved - b)) <= EXACT
        assert power(p.thrust) <= power(minimum_thrust.allocate(b).thrust) * (1 + 1e-9) + 1e-9


def test_disabled_thruster_takes_no_thrust_and_the_rest_stay_exact(cfg):
    capacity = cfg.column('capacity')
    capacity[cfg.names.index('heave_bow_port')] = 0.0
    allocator = make_allocator(cfg, capacity)
    assert allocator.lost_directions == []
    lower, upper = thrust_bounds(cfg, capacity)
    rng = np.random.default_rng(4)
    for b in random_attainable(cfg, rng, 200, capacity):
        result = allocator.allocate(b)
        assert result.thrust[cfg.names.index('heave_bow_port')] == 0.0
        assert np.max(np.abs(result.achieved - b)) <= EXACT
        assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
        assert np.all(result.thrust <= upper + BOUND_TOLERANCE)


def test_derated_thruster_keeps_within_its_reduced_range(cfg):
    capacity = cfg.column('capacity')
    capacity[0] = 0.3
    result = make_allocator(cfg, capacity).allocate(np.array([400.0, 0, 0, 0, 0, 0]))
    assert result.thrust[0] <= 0.3 * cfg.thrusters[0].max_forward_thrust + BOUND_TOLERANCE
    assert result.saturated


def test_lost_dof_is_reported_and_the_rest_is_allocated_best(cfg):
    capacity = cfg.column('capacity')
    for name in ('sway_bow', 'sway_stern'):
        capacity[cfg.names.index(name)] = 0.0
    allocator = make_allocator(cfg, capacity)
    assert len(allocator.lost_directions) == 1
    assert 'sway' in allocator.lost_directions[0]
    lower, upper = thrust_bounds(cfg, capacity)
    A = cfg.geometry.matrix
    # Sway cannot be made; the other axes of this command are attainable and exact.
    b = np.array([50.0, 30.0, 20.0, 0.0, 0.0, 10.0])
    result = allocator.allocate(b)
    assert result.saturated and abs(result.shortfall[1] - 30.0) < 1e-6
    np.testing.assert_allclose(result.achieved[[0, 2, 3, 4, 5]], b[[0, 2, 3, 4, 5]],
                               atol=1e-6)
    optimum = optimal_weighted_error(A, b, lower, upper, np.ones(6))
    assert result.weighted_error <= optimum * (1 + 1e-6) + 1e-9
    # A wrench without sway stays exact.
    exact = allocator.allocate(np.array([50.0, 0.0, 20.0, 0.0, 0.0, 10.0]))
    assert not exact.saturated


def test_no_thruster_left_gives_zero_thrust(cfg):
    allocator = make_allocator(cfg, np.zeros(len(cfg.names)))
    result = allocator.allocate(np.array([10.0, 0, 0, 0, 0, 0]))
    assert result.method == NO_THRUSTERS and result.saturated
    assert np.all(result.thrust == 0.0) and np.all(result.achieved == 0.0)
    assert len(allocator.lost_directions) == 6


def test_uncontrolled_axes_are_ignored_but_reported(cfg):
    five = cfg.with_values({'controlled_axes': ['surge', 'sway', 'heave', 'pitch', 'yaw']})
    allocator = make_allocator(five)
    b = np.array([50.0, 10.0, 20.0, 500.0, 5.0, 5.0])  # the roll command is not controlled
    result = allocator.allocate(b)
    assert not result.saturated and result.shortfall[3] == 0.0
    np.testing.assert_allclose(result.achieved[[0, 1, 2, 4, 5]], b[[0, 1, 2, 4, 5]], atol=1e-6)
    np.testing.assert_allclose(result.achieved, five.geometry.full @ result.thrust)
    assert abs(result.achieved[3] - 500.0) > 1.0


def test_center_of_mass_change_rebuilds_the_tcm(cfg):
    moved = cfg.with_values({'center_of_mass': [0.3, 0.0, 0.3]})
    b = np.array([100.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    before = make_allocator(cfg).allocate(b)
    after = make_allocator(moved).allocate(b)
    assert np.max(np.abs(after.thrust - before.thrust)) > 1.0
    np.testing.assert_allclose(moved.geometry.full @ after.thrust, b, atol=1e-6)


def test_deadzone_avoidance_keeps_thrusters_out_of_the_band(cfg):
    min_thrust = cfg.column('min_thrust')
    plain = make_allocator(cfg)
    avoiding = make_allocator(cfg.with_values({'allocation.deadzone_avoidance': True}))
    lower, upper = thrust_bounds(cfg)
    rng = np.random.default_rng(5)
    before = after = 0
    for b in random_attainable(cfg, rng, 60) * 0.1:
        before += deadband_count(plain.allocate(b).thrust, min_thrust) > 0
        result = avoiding.allocate(b)
        assert np.max(np.abs(result.achieved - b)) <= EXACT
        assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
        assert np.all(result.thrust <= upper + BOUND_TOLERANCE)
        assert result.deadband_unavoidable == (deadband_count(result.thrust, min_thrust) > 0)
        after += deadband_count(result.thrust, min_thrust) > 0
    assert before > 30 and after == 0


def test_deadzone_without_nullspace_is_reported_unavoidable():
    tcm = np.eye(6)  # one thruster per axis: no nullspace to move in
    allocator = ConstrainedAllocator(tcm, range(6), -np.full(6, 50.0), np.full(6, 50.0),
                                     np.ones(6), np.ones(6), np.ones(6), np.full(6, 5.0))
    result = allocator.allocate(np.array([2.0, 10.0, 0, 0, 0, 0]))
    assert result.deadband_unavoidable and not result.saturated
    np.testing.assert_allclose(result.thrust, [2.0, 10.0, 0, 0, 0, 0])


def test_baselines_stay_within_bounds(cfg):
    lower, upper = thrust_bounds(cfg)
    b = np.array([600.0, 0, 300.0, 0, 0, 100.0])
    for baseline in (PseudoInverseClipAllocator(cfg), PseudoInverseScalingAllocator(cfg)):
        result = baseline.allocate(b)
        assert result.saturated
        assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
        assert np.all(result.thrust <= upper + BOUND_TOLERANCE)


def well_posed(A):
    """No direction between clearly spanned and clearly lost (1e-12 < s/s_max < 1e-5).

    The allocator treats s/s_max < 1e-9 as lost; geometries near that threshold (a
    thruster with a 1e-8 m moment arm) are ill-posed for any tolerance-based solver.
    """
    if A.size == 0:
        return True
    s = np.linalg.svd(A, compute_uv=False)
    if s[0] == 0.0:
        return True
    relative = s / s[0]
    return bool(np.all((relative < 1e-12) | (relative > 1e-5)))


unit_vectors = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1)


@st.composite
def problems(draw):
    n = draw(st.integers(1, 9))
    positions = np.array(draw(st.lists(st.lists(st.floats(-3, 3), min_size=3, max_size=3),
                                       min_size=n, max_size=n)))
    directions = np.array([v / np.linalg.norm(v) for v in draw(
        st.lists(unit_vectors, min_size=n, max_size=n))])
    com = np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)))
    forward = np.array(draw(st.lists(st.floats(1, 300), min_size=n, max_size=n)))
    reverse = np.array(draw(st.lists(st.floats(1, 300), min_size=n, max_size=n)))
    capacity = np.array(draw(st.lists(st.sampled_from([0.0, 0.25, 0.7, 1.0, 1.0, 1.0]),
                                      min_size=n, max_size=n)))
    axes = draw(st.lists(st.sampled_from(range(6)), min_size=1, max_size=6, unique=True))
    axis_weights = np.array(draw(st.lists(st.floats(0.1, 10), min_size=6, max_size=6)))
    asymmetric = draw(st.booleans())
    q_forward = np.array(draw(st.lists(st.floats(0.1, 10), min_size=n, max_size=n)))
    q_reverse = (np.array(draw(st.lists(st.floats(0.1, 10), min_size=n, max_size=n)))
                 if asymmetric else q_forward)
    kind = draw(st.sampled_from(['attainable', 'scaled', 'random']))
    unit = np.array(draw(st.lists(st.floats(-1, 1), min_size=n, max_size=n)))
    scale = draw(st.floats(0.0, 3.0))
    random_wrench = np.array(draw(st.lists(st.floats(-500, 500), min_size=6, max_size=6)))
    tcm = thruster_configuration_matrix(positions, directions, com)
    lower, upper = -reverse * capacity, forward * capacity
    thrust = np.where(unit > 0, unit * upper, -unit * lower)
    wrench = {'attainable': tcm @ thrust, 'scaled': scale * (tcm @ thrust),
              'random': random_wrench}[kind]
    return tcm, sorted(axes), lower, upper, q_forward, q_reverse, axis_weights, wrench


def test_ill_conditioned_attainable_wrench_is_polished_to_exact():
    # Found by hypothesis: a thruster whose effect on sway is 2e-7 must give -5.1 N. daqp's
    # tolerances call the exact QP infeasible, and least squares misses by 1.02e-6.
    tcm = np.zeros((6, 5))
    tcm[0, 2], tcm[1, 2], tcm[1, 3] = 1.0, 2e-7, 1.0
    tcm[2, [0, 1, 4]] = 1.0
    lower = np.array([0.0, 0.0, -10.25, -0.25, 0.0])
    upper = np.array([0.0, 0.0, 0.25, 0.25, 0.0])
    allocator = ConstrainedAllocator(tcm, [1], lower, upper, np.ones(5), np.ones(5), np.ones(6))
    result = allocator.allocate(np.array([0.0, -0.25000102, 0.0, 0.0, 0.0, 0.0]))
    assert result.method == EXACT_POLISHED and not result.saturated
    assert abs(tcm[1] @ result.thrust + 0.25000102) <= 1e-12
    assert np.all(result.thrust >= lower) and np.all(result.thrust <= upper)
    assert result.thrust[2] == pytest.approx(-5.1)


def test_a_moderate_command_on_a_huge_pseudo_inverse_reports_its_own_error():
    # Found by hypothesis: yaw from a 1.2e-7 m arm, 120 N m commanded. The pseudo-inverse
    # is beyond HUGE_OVERSHOOT; the command was then scaled *up* to 1e6 and, failing again,
    # given zero thrust with the error measured against a zero wrench: 0, "not saturated".
    tcm = np.zeros((6, 5))
    tcm[1, 0], tcm[2, 1:] = 1.0, 1.0
    tcm[2, 0] = tcm[3, 0] = 1.1920929e-07
    lower, upper = np.array([-0.25, 0, 0, 0, 0]), np.array([0.25, 0, 0, 0, 0])
    allocator = ConstrainedAllocator(tcm, [3], lower, upper, np.ones(5), np.ones(5),
                                     np.ones(6))
    result = allocator.allocate(np.array([0.0, 0.0, 0.0, 120.0, 0.0, 0.0]))
    assert result.saturated and result.method == LEAST_SQUARES_QP
    assert result.thrust[0] == pytest.approx(0.25)  # the most that arm gives
    assert result.weighted_error == pytest.approx(120.0 - 0.25 * 1.1920929e-07)
    assert result.shortfall[3] == pytest.approx(result.weighted_error)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_property_bounds_hold_exact_when_attainable_never_nan(problem):
    tcm, axes, lower, upper, q_forward, q_reverse, axis_weights, wrench = problem
    assume(well_posed(tcm[axes][:, upper > lower]))
    allocator = ConstrainedAllocator(tcm, axes, lower, upper, q_forward, q_reverse,
                                     axis_weights)
    result = allocator.allocate(wrench)
    assert np.all(np.isfinite(result.thrust)) and np.all(np.isfinite(result.achieved))
    assert np.all(np.isfinite(result.shortfall)) and np.isfinite(result.weighted_error)
    assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
    assert np.all(result.thrust <= upper + BOUND_TOLERANCE)
    np.testing.assert_allclose(result.achieved, tcm @ result.thrust, atol=1e-9)
    A = tcm[axes]
    b = wrench[axes]
    margin = attainability_margin(A, b, lower, upper)
    if margin is not None and margin > 1e-6:
        assert np.max(np.abs(A @ result.thrust - b)) <= EXACT, margin
        assert not result.saturated
    w = axis_weights[axes]
    # The reported error is the thrusts' own; scipy's BVLS, the reference, is no better (it
    # can be worse: it once gave 0.011 on a wrench that these thrusts reproduce to 1e-14).
    independent = float(np.linalg.norm(w * (A @ result.thrust - b)))
    assert result.weighted_error == pytest.approx(independent, rel=1e-6, abs=1e-9)
    optimum = optimal_weighted_error(A, b, lower, upper, w)
    assert result.weighted_error <= optimum * (1 + 1e-6) + 1e-6


@settings(max_examples=60, deadline=None)
@given(problems(), st.floats(0.5, 20))
def test_property_deadzone_avoidance_keeps_the_wrench(problem, min_thrust):
    tcm, axes, lower, upper, q_forward, q_reverse, axis_weights, wrench = problem
    mins = np.minimum(np.full(len(lower), min_thrust), 0.5 * np.minimum(upper, -lower))
    plain = ConstrainedAllocator(tcm, axes, lower, upper, q_forward, q_reverse, axis_weights)
    avoiding = ConstrainedAllocator(tcm, axes, lower, upper, q_forward, q_reverse,
                                    axis_weights, mins)
    reference = plain.allocate(wrench)
    result = avoiding.allocate(wrench)
    assert np.all(result.thrust >= lower - BOUND_TOLERANCE)
    assert np.all(result.thrust <= upper + BOUND_TOLERANCE)
    np.testing.assert_allclose(result.achieved[axes], reference.achieved[axes], atol=1e-6)
    assert result.deadband_unavoidable == (deadband_count(result.thrust, mins) > 0)


@pytest.mark.parametrize('bad', [[math.inf, 0, 0, 0, 0, 0], [0, 0, -math.inf, 0, 0, 0],
                                 [0, math.nan, 0, 0, 0, 0]], ids=['inf', '-inf', 'nan'])
def test_a_non_finite_wrench_is_refused_before_any_arithmetic(cfg, bad):
    """inf times a zero of the pseudo-inverse is NaN: the allocator names the wrench instead,
    without a RuntimeWarning from inside (warnings are errors here)."""
    allocator = make_allocator(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(ValueError, match='wrench must be finite'):
            allocator.allocate(np.array(bad, dtype=float))
        huge = allocator.allocate(np.array([1e308, -1e308, 0, 0, 0, 1e308]))
    assert np.all(np.isfinite(huge.thrust))


def test_a_non_finite_value_on_an_uncontrolled_axis_is_ignored(cfg):
    cfg = cfg.with_values({'controlled_axes': ['surge', 'sway', 'heave', 'yaw']})
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        out = make_allocator(cfg).allocate(np.array([10.0, 0, 0, math.nan, math.inf, 0]))
    assert np.all(np.isfinite(out.thrust)) and out.achieved[0] == pytest.approx(10.0)
