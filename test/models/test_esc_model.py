"""Pure tests of the ESC thruster model, its identification from the Blue Robotics T200 tables
and its wiring into the thruster models and the config: no ROS."""

from pathlib import Path

import numpy as np
import pytest

from sauvim_thrusters.identification import esc_fit
from sauvim_thrusters.identification import esc_report
from sauvim_thrusters.models import thruster_model
from sauvim_thrusters.identification.bluerobotics_table import BenchTable, read_bluerobotics_table
from sauvim_thrusters.vehicle.config import ConfigError, SystemConfig, load_config
from sauvim_thrusters.vehicle.param_schema import thruster_param
from sauvim_thrusters.vehicle.thruster_config import esc_parameters
from sauvim_thrusters.models.esc_model import (INPUT_LIMIT, SUPPLY_MARGIN, EscBank, EscCurve,
                                               EscTable, PwmMap)
from sauvim_thrusters.identification.rig_data import RigDataError
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import THRUSTER_DATA

ROOT = Path(__file__).resolve().parents[2]
SUPPLIES = (10, 12, 16, 20)
needs_thruster_data = pytest.mark.skipif(not THRUSTER_DATA.is_dir(),
                                         reason=f'{THRUSTER_DATA} not present')


@pytest.fixture(scope='module')
def tables():
    return [read_bluerobotics_table(THRUSTER_DATA / f'T200_{s}V.csv') for s in SUPPLIES]


@pytest.fixture(scope='module')
def fit(tables):
    return esc_fit.fit_esc(tables)


def _curve(c3=0.0):
    """A small synthetic curve: speed = s * 3 * input past a 1 V dead band, T = 1e-3 w^2."""
    knots = np.linspace(-10.0, 10.0, 21)
    supplies = np.array([10.0, 15.0, 20.0])
    row = np.sign(knots) * np.maximum(np.abs(knots) - 1.0, 0.0) * 3.0
    return EscCurve(supplies, knots, np.array([s * row for s in supplies]), (1e-3, c3),
                    (8e-4, c3))


# --------------------------------------------------------------------------- model


def test_inverse_is_exact_saturates_and_gives_zero_for_zero():
    table = EscTable.of(_curve(), 15.0)
    for v in np.linspace(-10.0, 10.0, 81):
        if abs(v) > 1.0 + 1e-9:  # outside the dead band the map is invertible
            assert table.input_for(table.thrust_at(v)) == pytest.approx(v, abs=1e-9)
    assert table.input_for(0.0) == 0.0 and table.input_for(float('nan')) == 0.0
    assert table.input_for(1e-12) == 0.0
    assert table.input_for(1e6) == INPUT_LIMIT and table.input_for(-1e6) == -INPUT_LIMIT
    # a tiny thrust maps to the edge of the dead band, not into it
    assert table.input_for(1e-6) == pytest.approx(1.0, abs=1e-3)
    assert table.input_for(-1e-6) == pytest.approx(-1.0, abs=1e-3)
    thrusts = [table.thrust_at(v) for v in np.linspace(-10, 10, 401)]
    assert np.all(np.diff(thrusts) >= 0.0)


def test_supply_interpolation_is_exact_at_the_tables_and_bounded_outside():
    curve = _curve()
    for j, s in enumerate(curve.supply_voltages):
        np.testing.assert_allclose(curve.speeds_at(s), curve.speed_table[j], atol=1e-12)
    mid = curve.speeds_at(12.5)  # speed linear in s here: the blend is exact
    np.testing.assert_allclose(mid, 12.5 * curve.speed_table[0] / 10.0, atol=1e-9)
    assert curve.bounded_supply(20.5) == (20.5, False)
    assert curve.bounded_supply(30.0) == (20.0 + SUPPLY_MARGIN, True)
    assert curve.bounded_supply(1.0) == (10.0 - SUPPLY_MARGIN, True)
    bank = EscBank((curve, curve), [15.0, 15.0])
    assert bank.supply_clamped == 0
    bank.set_supply([15.0, 40.0])
    assert bank.supply_clamped == 1
    assert bank.tables[1].bounded_supply == 21.0


def test_supply_interpolation_is_the_blend_of_the_two_quadratics():
    """speeds_at (weights on the table's rows) against the quadratics fitted through three
    supplies each, blended across the bracket, and the lines outside."""
    knots = np.linspace(-10.0, 10.0, 21)
    supplies = np.array([10.0, 12.0, 16.0, 20.0])
    rng = np.random.default_rng(3)
    # rising with the input and with the supply, but not linearly in either
    row = np.sign(knots) * np.maximum(np.abs(knots) - 1.0, 0.0) ** 1.3
    table = np.array([row * (40.0 + s + 0.3 * s ** 2 + rng.uniform(0.0, 2.0)) for s in supplies])
    curve = EscCurve(supplies, knots, table, (1e-3, 0.0), (8e-4, 0.0))

    def quadratic(rows, at):
        return np.array([np.polyval(np.polyfit(supplies[rows], table[rows, k], 2), at)
                         for k in range(len(knots))])
    for at in np.linspace(12.01, 15.99, 9):  # bracket 12-16: both quadratics
        t = (at - 12.0) / 4.0
        expected = (1.0 - t) * quadratic([0, 1, 2], at) + t * quadratic([1, 2, 3], at)
        np.testing.assert_allclose(curve.speeds_at(at), expected, rtol=1e-9, atol=1e-9)
    for at in (10.5, 11.9):  # first bracket: the upper quadratic alone
        np.testing.assert_allclose(curve.speeds_at(at), quadratic([0, 1, 2], at), atol=1e-9)
    for at, rows in ((9.5, [0, 1]), (20.5, [2, 3])):  # outside: the line of the two nearest
        line = table[rows[0]] + (at - supplies[rows[0]]) / np.diff(supplies[rows]) * (
            table[rows[1]] - table[rows[0]])
        np.testing.assert_allclose(curve.speeds_at(at), line, atol=1e-9)


def test_thrusters_of_one_curve_share_tables_and_revisited_supplies_reuse_them():
    models = ThrusterModels.from_config(load_config(ROOT / 'config' / 'bluerov2_heavy.yaml'))
    tables = models.esc_tables
    assert all(t is tables[0] for t in tables)  # 8 T200s, one table
    reference = {s: EscTable.of(models.esc_curves[0], s) for s in (13.0, 14.25)}
    models.set_supply_voltage(13.0)
    at_13 = models.esc_tables[0]
    assert at_13 == reference[13.0]
    models.set_supply_voltage(14.25)
    assert models.esc_tables[0] == reference[14.25]
    models.set_supply_voltage(13.0)
    assert models.esc_tables[0] is at_13  # derived once
    per_thruster = np.linspace(13.0, 16.0, 8)  # a supply each: a table each
    models.set_supply_voltage(per_thruster)
    assert [t.supply for t in models.esc_tables] == per_thruster.tolist()
    for s in np.linspace(10.0, 20.0, thruster_model.TABLE_CACHE + 50):
        models.set_supply_voltage(s)
    assert len(models._derived) == thruster_model.TABLE_CACHE  # bounded
    assert models.esc_tables[0] == EscTable.of(models.esc_curves[0], 20.0)


def test_thrust_of_speed_inverts():
    curve = _curve(c3=2e-7)
    w = np.linspace(-400.0, 400.0, 81)
    np.testing.assert_allclose(curve.speed_of_thrust(curve.thrust_of_speed(w)), w, atol=1e-6)


def test_bad_curves_name_the_field():
    good = _curve()
    with pytest.raises(ValueError, match='strictly increasing'):
        EscCurve(good.supply_voltages[::-1], good.input_knots, good.speed_table,
                 (1e-3, 0.0), (1e-3, 0.0))
    falling = good.speed_table.copy()
    falling[1, 15] = 0.0
    with pytest.raises(ValueError, match=r'row 2 \(15 V\) must rise'):
        EscCurve(good.supply_voltages, good.input_knots, falling, (1e-3, 0.0), (1e-3, 0.0))
    with pytest.raises(ValueError, match='c2 > 0'):
        EscCurve(good.supply_voltages, good.input_knots, good.speed_table, (0.0, 0.0),
                 (1e-3, 0.0))


def test_pwm_map_standard_reversed_and_clamped():
    standard = PwmMap()
    np.testing.assert_allclose(standard.to_pwm([-10.0, 0.0, 5.0, 10.0]),
                               [1100.0, 1500.0, 1700.0, 1900.0])
    np.testing.assert_allclose(standard.to_input([1100.0, 1300.0, 1500.0, 2000.0]),
                               [-10.0, -5.0, 0.0, 10.0])
    reversed_esc = PwmMap(1500.0, 1100.0, 1900.0)
    np.testing.assert_allclose(reversed_esc.to_pwm([10.0, -10.0]), [1100.0, 1900.0])
    np.testing.assert_allclose(reversed_esc.to_input([1200.0]), [7.5])
    with pytest.raises(ValueError, match='opposite sides'):
        PwmMap(1500.0, 1900.0, 1950.0)


# --------------------------------------------------------------------------- T200 fit


@needs_thruster_data
def test_t200_fit_predicts_held_out_supplies_within_3_percent(fit):
    """Issue 13 done-when 1 and 2: leave one supply out, both directions, and the inverse."""
    assert [h.supply for h in fit.held_out] == [12.0, 16.0]
    for h in fit.held_out:
        assert h.forward.max_percent <= 3.0 and h.forward.rms_percent <= 1.5, h
        assert h.inverse.points == 200
        assert h.inverse.max_percent <= 3.0, h
    for s in fit.supplies:  # in-sample
        assert s.thrust.max_percent <= 3.0 and s.thrust.rms_percent <= 1.0


@needs_thruster_data
def test_t200_thrust_from_speed_within_3_percent_on_every_supply(fit):
    """Done-when 3: one thrust-speed curve for all supplies, both directions."""
    for s in fit.supplies:
        for direction, e in s.speed_curve.items():
            assert e.max_percent <= 3.0, (s.table.supply_voltage, direction, e)
    # T / w^2 rises over the range: the cubic term is what T = k w|w| lacks
    assert fit.curve.forward_thrust_curve[1] > 0.0 and fit.curve.reverse_thrust_curve[1] > 0.0


@needs_thruster_data
def test_t200_paper_lines_are_the_worse_model_and_no_current_limit(fit):
    """Done-when 4 (ESC side): the lines' real error, and nothing about a current limit."""
    assert fit.worst_lines.max_percent > 2 * fit.worst.max_percent
    assert esc_report.better_model_warning(fit) is None
    doc = esc_report.report(fit, 16.0)
    assert doc['current_limit'] is None and doc['recommended_gain'] is None
    text = esc_report.summary(fit, ['t'], 16.0, [])
    assert 'No current limit' in text and 'paper lines max 6.89 N (10.5 %' in text


@needs_thruster_data
def test_bench_table_problems_across_files(tables, tmp_path):
    same_supply = BenchTable('copy.csv', 16.0, tables[0].pwm_us, tables[0].rpm,
                             tables[0].current_a, tables[0].thrust_n * 1.01)
    with pytest.raises(RigDataError, match='has the same supply as') as err:
        esc_fit.fit_esc([tables[2], same_supply])
    assert err.value.column == 'Voltage (V)'
    duplicate = BenchTable('dup.csv', 13.0, tables[1].pwm_us, tables[1].rpm,
                           tables[1].current_a, tables[1].thrust_n)
    with pytest.raises(RigDataError, match='same RPM and thrust rows'):
        esc_fit.fit_esc([tables[1], duplicate])
    thrust = tables[2].thrust_n.copy()
    k = int(np.flatnonzero(tables[2].pwm_us == 1800)[0])
    thrust[k] = 5.0  # a bad row in the forward curve
    bad = BenchTable(tables[2].source, 16.0, tables[2].pwm_us, tables[2].rpm,
                     tables[2].current_a, thrust, tables[2].lines)
    result = esc_fit.fit_esc([tables[0], bad, tables[3]], held_out=False)
    warning = next(w for w in result.warnings if 'non-monotone' in w)
    assert f'line {tables[2].lines[k]}, column Force (Kg f)' in warning
    half = BenchTable('half.csv', 16.0, tables[2].pwm_us[:150], tables[2].rpm[:150],
                      tables[2].current_a[:150], tables[2].thrust_n[:150])
    with pytest.raises(RigDataError, match='full forward throttle'):
        esc_fit.fit_esc([half])


# --------------------------------------------------------------------------- config wiring


@pytest.fixture(scope='module')
def esc_cfg(fit):
    """config/sauvim.yaml with two thrusters made T200s on ESCs at 16 V."""
    cfg = load_config(str(ROOT / 'config' / 'sauvim.yaml'))
    params = cfg.to_parameters()
    esc = esc_report.esc_config(fit, 16.0)
    for name in ('sway_bow', 'sway_stern'):
        for field in ('max_forward_thrust', 'max_reverse_thrust', 'forward_slope',
                      'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
                      'forward_thrust_coeff', 'reverse_thrust_coeff'):
            del params[thruster_param(name, field)]
        params.update(esc_parameters(name, esc))
    return SystemConfig.from_parameters(params)


@needs_thruster_data
def test_esc_thrusters_use_their_model_and_the_others_keep_the_lines(esc_cfg, fit):
    cfg = esc_cfg
    models = ThrusterModels.from_config(cfg)
    lines = ThrusterModels.from_config(load_config(str(ROOT / 'config' / 'sauvim.yaml')))
    j = cfg.names.index('sway_bow')
    assert models.kinds[j] == 'esc' and models.kinds[0] == 'lines'
    bank = EscBank((fit.curve,), [16.0])
    t = cfg.thrusters[j]
    # bounds: full throttle at the nominal supply, rounded down
    assert t.max_forward_thrust == pytest.approx(bank.max_forward_thrust[0], abs=0.1)
    assert t.max_forward_thrust <= bank.max_forward_thrust[0]
    thrust = np.linspace(-30.0, 40.0, 8)
    v = models.thrust_to_voltage(thrust)
    assert v[j] == pytest.approx(bank.input_for([thrust[j]])[0])
    np.testing.assert_array_equal(np.delete(v, [j, j + 1]),
                                  np.delete(lines.thrust_to_voltage(thrust), [j, j + 1]))
    np.testing.assert_allclose(models.voltage_to_thrust(v)[j], thrust[j], atol=1e-6)
    w = np.full(8, 250.0)
    assert models.thrust_from_speed(w)[j] == pytest.approx(float(fit.curve.thrust_of_speed(250.0)))
    assert models.speed_from_thrust(models.thrust_from_speed(w))[j] == pytest.approx(250.0)
    # a battery reading moves the ESC thrusters' curve and limits, not the lines'
    models.set_supply_voltage(12.0)
    rev, fwd = models.thrust_limits()
    assert fwd[j] == pytest.approx(EscBank((fit.curve,), [12.0]).max_forward_thrust[0])
    assert fwd[0] == cfg.thrusters[0].max_forward_thrust
    assert abs(models.thrust_to_voltage(thrust)[j]) > abs(v[j])
    # round trip through the parameters
    again = SystemConfig.from_parameters(cfg.to_parameters())
    assert again.thrusters[j].esc.supply_voltage == 16.0
    np.testing.assert_array_equal(again.thrusters[j].esc.curve.speed_table,
                                  t.esc.curve.speed_table)


@needs_thruster_data
@pytest.mark.parametrize('key, value, words', [
    ('supply_voltage', 30.0, 'outside what the ESC model covers'),
    ('supply_voltage', None, 'is required'),
    ('esc.speed_table', [1.0, 2.0], 'must hold 4 x 21 = 84 speeds'),
    ('esc.input_knots', list(np.linspace(-8, 8, 21)), r'must run from -10 to \+10 V'),
    ('esc.forward_thrust_curve', [-1e-4, 0.0], 'c2 > 0'),
    ('pwm.reverse', 1950.0, 'opposite sides of neutral'),
    ('max_forward_thrust', 80.0, 'more than the ESC model gives at full forward throttle'),
    ('model', 'propeller', 'is not one of lines, esc'),
])
def test_bad_esc_parameters_are_rejected_by_name(esc_cfg, key, value, words):
    params = esc_cfg.to_parameters()
    params[thruster_param('sway_bow', key)] = value
    with pytest.raises(ConfigError, match=words) as err:
        SystemConfig.from_parameters(params)
    assert err.value.param.startswith('thrusters.sway_bow.')


@needs_thruster_data
def test_esc_rig_csv_with_a_supply_column_gives_the_same_fit(tables, fit, tmp_path):
    rows = [','.join(esc_fit.RIG_COLUMNS)]
    for t in tables:
        v = PwmMap().to_input(t.pwm_us)
        rows += [','.join(repr(float(c)) for c in (x, th, w, i, t.supply_voltage))
                 for x, th, w, i in zip(v, t.thrust_n, t.speed_rad_s, t.current_a)]
    path = tmp_path / 'esc_rig.csv'
    path.write_text('\n'.join(rows) + '\n')
    again = esc_fit.fit_esc(esc_fit.tables_from_rig_csv(path), held_out=False)
    np.testing.assert_allclose(again.curve.speed_table, fit.curve.speed_table, atol=1e-9)
    np.testing.assert_allclose(again.curve.forward_thrust_curve,
                               fit.curve.forward_thrust_curve, rtol=1e-9)
    path.write_text('\n'.join(rows[:5] + [rows[3]]) + '\n')
    with pytest.raises(RigDataError, match='given twice') as err:
        esc_fit.tables_from_rig_csv(path)
    assert err.value.line == 6 and err.value.column == 'voltage_V'
    path.write_text('voltage_V,thrust_N\n1,2\n')
    with pytest.raises(RigDataError, match='missing column'):
        esc_fit.tables_from_rig_csv(path)


@needs_thruster_data
def test_a_new_supply_voltage_derives_the_bounds_again(esc_cfg, fit):
    j = esc_cfg.names.index('sway_bow')
    assert set(esc_cfg.thrusters[j].esc.derived) >= {'max_forward_thrust', 'forward_slope'}
    params = esc_cfg.to_parameters()
    assert thruster_param('sway_bow', 'max_forward_thrust') not in params  # derived again
    low = esc_cfg.with_values({thruster_param('sway_bow', 'supply_voltage'): 12.0})
    full = EscBank((fit.curve,), [12.0]).max_forward_thrust[0]
    assert full - 0.1 <= low.thrusters[j].max_forward_thrust <= full
    given = esc_cfg.with_values({thruster_param('sway_bow', 'max_forward_thrust'): 30.0})
    assert given.thrusters[j].max_forward_thrust == 30.0
    assert given.with_values({}).thrusters[j].max_forward_thrust == 30.0  # stays given
