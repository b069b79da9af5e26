"""Pure tests of the rig-data fit (calibration) and the virtual rig: no ROS."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from sauvim_thrusters.identification import calibration as cal
from sauvim_thrusters.identification import line_fits
from sauvim_thrusters.identification import rig_data
from sauvim_thrusters.identification import tuning_report
from sauvim_thrusters.tools import virtual_rig
from sauvim_thrusters.vehicle.config import SystemConfig, load_config
from sauvim_thrusters.vehicle.param_schema import thruster_param
from sauvim_thrusters.vehicle.params_file import flatten, read_params_file
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import RIG_DATA, THRUSTER_DATA

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'sauvim.yaml'
RIG_FILES = ('large_thruster_rig', 'small_thruster_rig')
needs_rig_data = pytest.mark.skipif(not RIG_DATA.is_dir(), reason=f'{RIG_DATA} not present')


def _csv(rows, header=','.join(rig_data.COLUMNS)):
    return header + '\n' + '\n'.join(rows) + '\n'


def _rig(name: str):
    runs = rig_data.read_rig_csv(RIG_DATA / f'{name}.csv')
    truth = yaml.safe_load((RIG_DATA / f'{name}.truth.yaml').read_text())
    return cal.calibrate(runs), truth


@pytest.fixture(scope='module')
def default_cfg():
    return load_config(str(CONFIG))


@pytest.fixture(scope='module')
def virtual_fits(default_cfg):
    """The virtual rig of one large and one small thruster, through the CSV text, fitted."""
    out = {}
    for name in ('surge_port', 'sway_bow'):
        t = default_cfg.thrusters[default_cfg.names.index(name)]
        result = virtual_rig.sweep(t.plant, step=1.0 / default_cfg.simulation_rate,
                                   speed_window=default_cfg.speed_window)
        assert result.settled
        runs = rig_data.parse_rig_csv(rig_data.format_rig_csv(result.runs), f'{name}.csv')
        calibration = cal.calibrate(runs)
        model = tuning_report.config_model(calibration, calibration.default_run())
        out[name] = (t, result, calibration, model)
    return out


# --------------------------------------------------------------------- shared rig data


@needs_rig_data
@pytest.mark.parametrize('name', RIG_FILES)
def test_shared_rig_tuned_run_matches_truth(name):
    calibration, truth = _rig(name)
    tuned = calibration.run('tuned')
    assert tuned.forward.line.slope.value == pytest.approx(truth['tuned_fwd_slope_N_per_V'],
                                                           rel=0.03)
    assert tuned.reverse.line.slope.value == pytest.approx(truth['tuned_rev_slope_N_per_V'],
                                                           rel=0.03)
    assert tuned.deadzone.value == pytest.approx(truth['tuned_deadzone_V'], abs=0.1)
    model = calibration.model
    assert model.k('forward').value == pytest.approx(truth['k_f'], rel=0.03)
    assert model.k('reverse').value == pytest.approx(truth['k_r'], rel=0.03)
    assert model.current_limit.value == pytest.approx(truth['I_max'], rel=0.05)
    assert calibration.tuning.gain == pytest.approx(truth['tuned_gain'], rel=0.05)
    assert model.friction_current.value == pytest.approx(truth['i_f'], rel=0.05)
    assert model.thrust_per_amp['forward'].value == pytest.approx(truth['r_f'], rel=0.03)
    assert model.thrust_per_amp['reverse'].value == pytest.approx(truth['r_r'], rel=0.03)
    assert model.one_curve


@needs_rig_data
@pytest.mark.parametrize('name', RIG_FILES)
def test_shared_rig_every_run_matches_truth(name):
    calibration, truth = _rig(name)
    for fit in calibration.runs:
        run = fit.run.name
        assert fit.gain == pytest.approx(truth[f'{run}_gain'], rel=0.02)
        assert fit.forward.line.slope.value == pytest.approx(
            truth[f'{run}_fwd_slope_N_per_V'], rel=0.03)
        assert fit.reverse.line.slope.value == pytest.approx(
            truth[f'{run}_rev_slope_N_per_V'], rel=0.03)
        assert fit.deadzone.value == pytest.approx(truth[f'{run}_deadzone_V'], abs=0.1)
        expected_bias = 0.0 if run == 'tuned' else truth['offset_bias_V']
        assert fit.offset_bias.value == pytest.approx(expected_bias, abs=0.05)
        # Only the high-gain run reaches the current limit before +-10 V.
        for d in cal.DIRECTIONS:
            on_limit = int(np.sum(fit.amplifier.on_limit
                                  & (np.sign(fit.run.current) == (1 if d == 'forward' else -1))))
            assert (on_limit >= 5) == (run == 'high_gain'), (run, d, on_limit)
    tuned = calibration.run('tuned')
    assert tuning_report.reaches_limit(calibration, tuned, 'forward')
    assert not tuning_report.reaches_limit(calibration, calibration.run('low_gain'), 'forward')


@needs_rig_data
def test_shared_small_rig_warns_about_the_sparse_low_gain_reverse_run():
    calibration, _ = _rig('small_thruster_rig')
    low = calibration.run('low_gain')
    assert low.reverse.direct.n == 3  # three readings above the sensor's 18 N
    warning = next(w for w in calibration.warnings if "'low_gain'" in w and 'reverse' in w)
    assert 'only 3 reverse thrust readings' in warning and '95 % confidence' in warning
    assert 'lines 2-42' in warning
    # The line through the shaft speed still pins the slope down.
    assert low.reverse.line.slope.value == pytest.approx(2.332, rel=0.03)


# --------------------------------------------------------------------- virtual rig


def test_virtual_rig_sweep_is_the_rig_format(virtual_fits, default_cfg):
    t, result, _, _ = virtual_fits['surge_port']
    assert [r.name for r in result.runs] == ['low_gain', 'high_gain', 'tuned']
    low, high, tuned = result.runs
    plant = t.plant
    assert low.gain == pytest.approx(0.55 * plant.amplifier_gain)
    assert high.gain == pytest.approx(2.2 * plant.amplifier_gain)
    assert (tuned.gain, tuned.offset_bias) == (plant.amplifier_gain, plant.offset_bias)
    assert low.offset_bias == high.offset_bias == 0.24
    for run in result.runs:
        np.testing.assert_allclose(run.voltage, np.arange(-10.0, 10.01, 0.5))
        readings = run.thrust[~np.isnan(run.thrust)]
        assert np.all(np.abs(readings) >= 18.0)  # the force sensor's blind band
        assert np.all(np.abs(run.current) <= plant.current_limit + 0.3)
    # Inside the tuned dead zone (|v| <= i_f / G = 0.5 V) the shaft stands still.
    stopped = np.abs(tuned.voltage) <= 0.5
    assert np.all(tuned.speed[stopped] == 0.0) and np.all(tuned.speed[~stopped] != 0.0)
    # Settled: the Hall speed matches the analytic steady state within noise + quantisation.
    from sauvim_thrusters.plant.simulation import ThrusterSimulation
    expected = ThrusterSimulation((plant,)).steady_state_speed(tuned.voltage[:, None])[:, 0]
    assert np.max(np.abs(tuned.speed - expected)) < 5 * 0.4 + 0.3
    text = rig_data.format_rig_csv(result.runs)
    again = rig_data.parse_rig_csv(text, 'x.csv')
    for a, b in zip(result.runs, again):
        np.testing.assert_allclose(a.voltage, b.voltage)
        np.testing.assert_allclose(a.speed, b.speed, atol=5e-4)
        np.testing.assert_array_equal(np.isnan(a.thrust), np.isnan(b.thrust))
    assert text.splitlines()[0] == ','.join(rig_data.COLUMNS)


@pytest.mark.parametrize('name', ['surge_port', 'sway_bow'])
def test_virtual_rig_round_trip_recovers_the_default_config(virtual_fits, name):
    """Simulate -> fit -> config: every model field of the default config within 2 %."""
    t, _, calibration, model = virtual_fits[name]
    fields = model.fields
    for key in ('forward_slope', 'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
                'forward_thrust_coeff', 'reverse_thrust_coeff', 'max_forward_thrust',
                'max_reverse_thrust'):
        assert fields[key] == pytest.approx(getattr(t, key), rel=0.02), key
    # The config's offset is 0, so no relative error: within 3 sigma of the fit's own error
    # (about 0.005 V: the tuned run's zero crossings and its current).
    offset_se = calibration.default_run().offset_bias.se
    assert abs(fields['voltage_offset'] - t.voltage_offset) <= 3.0 * offset_se < 0.03
    # The config's max thrusts are the tuned plant's capability r (I_limit - i_f) at +-10 V.
    truth = virtual_rig.truth(t.plant)
    capability = truth['I_max'] - truth['i_f']
    assert t.max_forward_thrust == pytest.approx(truth['r_f'] * capability, rel=1e-6)
    assert t.max_reverse_thrust == pytest.approx(truth['r_r'] * capability, rel=1e-6)
    assert calibration.tuning.gain == pytest.approx(t.plant.amplifier_gain, rel=0.02)
    assert calibration.model.current_limit.value == pytest.approx(t.plant.current_limit,
                                                                  rel=0.02)


def test_virtual_rig_truth_matches_shared_truth_file(default_cfg):
    if not RIG_DATA.is_dir():
        pytest.skip(f'{RIG_DATA} not present')
    plant = default_cfg.thrusters[default_cfg.names.index('surge_port')].plant
    shared = yaml.safe_load((RIG_DATA / 'large_thruster_rig.truth.yaml').read_text())
    truth = virtual_rig.truth(plant)
    for key, value in shared.items():
        if key != 'offset_bias_V':  # the shared set's untuned bias is 0.240476, ours 0.24
            assert truth[key] == pytest.approx(value, rel=1e-3), key


def test_rig_settings_reject_bad_values():
    with pytest.raises(ValueError, match='voltage_step'):
        virtual_rig.RigSettings(voltage_step=0.0)
    with pytest.raises(ValueError, match='thrust_noise'):
        virtual_rig.RigSettings(thrust_noise=-1.0)


# --------------------------------------------------------------------- config output


def test_snippet_merged_into_the_config_gives_the_same_voltages(virtual_fits, tmp_path):
    """Done-when 3 (pure): the snippet loads as a params file; merged into the config, the
    allocator's model gives the original voltages within the fit's error."""
    original = read_params_file(str(CONFIG))
    old = SystemConfig.from_parameters(original)
    for name in ('surge_port', 'sway_bow'):
        _, _, _, model = virtual_fits[name]
        path = tmp_path / f'{name}.yaml'
        path.write_text(tuning_report.snippet_yaml(name, model, ['test']))
        snippet = read_params_file(str(path))
        assert set(snippet) == {thruster_param(name, f) for f in tuning_report.MODEL_FIELDS}
        assert all(isinstance(v, float) for v in snippet.values())  # ROS doubles
        doc = yaml.safe_load(path.read_text())
        assert flatten(doc['/**']['ros__parameters']) == snippet
        new = SystemConfig.from_parameters({**original, **snippet})
        j = old.names.index(name)
        before, after = ThrusterModels.from_config(old), ThrusterModels.from_config(new)
        top = min(old.thrusters[j].max_forward_thrust, new.thrusters[j].max_forward_thrust)
        bottom = min(old.thrusters[j].max_reverse_thrust, new.thrusters[j].max_reverse_thrust)
        for thrust in np.concatenate([np.linspace(-bottom, -1.0, 15), np.linspace(1.0, top, 15)]):
            command = np.zeros(len(old.names))
            command[j] = thrust
            line = model.lines['forward' if thrust > 0 else 'reverse']
            error = 3.0 * float(line.voltage_se(thrust)) + 2e-4  # 3 sigma + rounding
            v_old, v_new = before.thrust_to_voltage(command), after.thrust_to_voltage(command)
            assert abs(v_new[j] - v_old[j]) <= error, (name, thrust, v_new[j], v_old[j], error)
            others = np.arange(len(old.names)) != j
            np.testing.assert_array_equal(v_new[others], v_old[others])
        for w in (-80.0, -20.0, 20.0, 80.0):  # the estimator's T = k w|w|
            speed = np.zeros(len(old.names))
            speed[j] = w
            assert after.thrust_from_speed(speed)[j] == pytest.approx(
                before.thrust_from_speed(speed)[j], rel=0.02)


def test_compare_with_config_reports_fields_and_voltages(virtual_fits, default_cfg):
    _, _, _, model = virtual_fits['surge_port']
    merged = default_cfg.with_values(tuning_report.snippet_parameters('surge_port', model))
    table = tuning_report.compare_with_config(model, default_cfg, merged, 'surge_port')
    assert [row['field'] for row in table['fields']] == list(tuning_report.MODEL_FIELDS)
    assert len(table['voltages']) == 2 * len(tuning_report.COMPARISON_FRACTIONS)
    for row in table['voltages']:
        assert abs(row['difference']) <= 1.5 * row['fit_ci95'] + 2e-4
        assert abs(row['fit_voltage']) <= 10.0


def test_max_thrusts_respect_the_config_voltage_check(virtual_fits):
    """Rounded down so that dead zone + max / slope + offset stays within 10 V."""
    for name, (_, _, calibration, _) in virtual_fits.items():
        for fit in calibration.runs:
            f = tuning_report.config_model(calibration, fit).fields
            assert f['forward_deadzone'] + f['max_forward_thrust'] / f['forward_slope'] \
                + f['voltage_offset'] <= 10.0
            assert -f['reverse_deadzone'] - f['max_reverse_thrust'] / f['reverse_slope'] \
                + f['voltage_offset'] >= -10.0


def test_high_gain_config_ends_at_the_current_limit(virtual_fits):
    _, _, calibration, _ = virtual_fits['surge_port']
    high = calibration.run('high_gain')
    f = tuning_report.config_model(calibration, high).fields
    # Full thrust already at ~4.3 V: the current limit, not the 10 V input bound.
    v_full = f['forward_deadzone'] + f['max_forward_thrust'] / f['forward_slope'] \
        + f['voltage_offset']
    assert v_full == pytest.approx(12.0 / 2.64 - 0.24, abs=0.05)
    assert f['voltage_offset'] == pytest.approx(-0.24, abs=0.02)


# --------------------------------------------------------------------- model checks


def test_runs_off_one_thrust_curve_are_flagged(virtual_fits):
    _, result, _, _ = virtual_fits['surge_port']
    runs = list(result.runs)
    high = runs[1]
    runs[1] = dataclasses.replace(high, thrust=high.thrust * 1.15)
    calibration = cal.calibrate(runs)
    assert not calibration.model.one_curve
    assert calibration.model.curve_spread['forward'] > 0.1
    assert any('differs between runs' in w for w in calibration.warnings)


def test_without_a_current_limit_the_gain_is_unknown(virtual_fits):
    _, result, _, _ = virtual_fits['surge_port']
    calibration = cal.calibrate([result.runs[0]])  # the low-gain run alone
    assert calibration.model.current_limit is None
    assert calibration.tuning.gain is None
    assert any('no run reaches the current limit' in w for w in calibration.warnings)
    f = tuning_report.config_model(calibration, calibration.runs[0]).fields
    assert f['forward_slope'] == pytest.approx(0.55 * 26.28, rel=0.03)


def test_current_limit_detection_on_a_clipped_line():
    rng = np.random.default_rng(3)
    v = np.arange(-10.0, 10.01, 0.5)
    i = np.clip(2.0 * (v + 0.3), -9.0, 9.0) + 0.05 * rng.standard_normal(len(v))
    amp = line_fits.fit_amplifier(v, i)
    assert amp.gain == pytest.approx(2.0, rel=0.01) and amp.bias == pytest.approx(0.3, abs=0.02)
    np.testing.assert_array_equal(amp.on_limit, np.abs(2.0 * (v + 0.3)) > 9.0)
    unclipped = line_fits.fit_amplifier(v, 0.4 * v + 0.05 * rng.standard_normal(len(v)))
    assert not unclipped.on_limit.any()


def test_fit_line_and_t_quantiles():
    line = line_fits.fit_line(np.array([0.0, 1.0, 2.0]), np.array([1.0, 3.0, 5.0]))
    assert (line.intercept, line.slope) == pytest.approx((1.0, 2.0))
    assert line.root == pytest.approx(-0.5)
    two = line_fits.fit_line(np.array([0.0, 1.0]), np.array([1.0, 2.0]))
    assert math.isnan(two.slope_se)  # no residual degrees of freedom
    assert line_fits.t975(1) == pytest.approx(12.706)
    assert line_fits.t975(20) == pytest.approx(2.086, abs=2e-3)
    assert line_fits.t975(60) == pytest.approx(2.000, abs=2e-3)
    assert line_fits.t975(100000) == pytest.approx(1.960, abs=1e-3)


# --------------------------------------------------------------------- bad CSV input

GOOD_ROW = 'tuned,1.2,0.0,1.0,25.0,22.8,1.2'


@pytest.mark.parametrize('text, line, column, words', [
    (_csv([GOOD_ROW], header='run,gain_A_per_V,offset_bias_V,voltage_V,thrust_N,current_A'),
     1, None, 'missing column(s) shaft_speed_rad_s'),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,abc,32.7,1.8']), 3, 'thrust_N', "non-numeric cell 'abc'"),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,25 N,32.7,1.8']), 3, 'thrust_N', 'mixed units'),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,30,310rpm,1.8']), 3, 'shaft_speed_rad_s',
     "carries the unit 'rpm'"),
    (_csv(['tuned,1.2,0.0,1.0,5.6,22.8,1.2'],
          header='run,gain_A_per_V,offset_bias_V,voltage_V,thrust_lbf,shaft_speed_rad_s,'
                 'current_A'), 1, '5 (thrust_lbf)', 'mixed units'),
    (_csv(['tuned,1.2,0.0,1.0,25.0,22.8,1.2', 'tuned,1.2,0.0,1500,25.0,22.8,1.2']), 3,
     'voltage_V', 'outside the amplifier input range'),
    (_csv([GOOD_ROW, 'tuned,1.3,0.0,1.5,30,32.7,1.8']), 3, 'gain_A_per_V', 'changes'),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,30,,1.8']), 3, 'shaft_speed_rad_s', 'empty cell'),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,30,nan,1.8']), 3, 'shaft_speed_rad_s', 'not a finite'),
    (_csv([GOOD_ROW, 'tuned,1.2,0.0,1.5,30,32.7']), 3, None, 'has 6 cells'),
    ('', 1, None, 'is empty'),
    (_csv([]), 2, None, 'no data rows'),
])
def test_bad_csv_is_rejected_naming_line_and_column(text, line, column, words):
    with pytest.raises(rig_data.RigDataError) as err:
        rig_data.parse_rig_csv(text, 'bench.csv')
    assert err.value.line == line and err.value.column == column
    assert words in str(err.value) and str(err.value).startswith('bench.csv, line')


def test_too_few_points_in_a_direction_is_an_error(virtual_fits):
    _, result, _, _ = virtual_fits['surge_port']
    tuned = result.runs[2]
    speed = np.where(tuned.voltage < 0, 0.0, tuned.speed)  # reverse never turns the shaft
    broken = dataclasses.replace(tuned, speed=speed)
    with pytest.raises(rig_data.RigDataError) as err:
        cal.calibrate([result.runs[0], result.runs[1], broken])
    assert err.value.column == 'shaft_speed_rad_s' and err.value.lines == (84, 124)
    assert 'only 0 reverse point(s)' in str(err.value)


def test_few_points_give_a_warning_with_the_confidence(virtual_fits):
    _, result, _, _ = virtual_fits['surge_port']
    tuned = result.runs[2]
    keep = (tuned.voltage >= -2.0)  # reverse: only -2.0 .. -1.0 V past the dead zone
    sparse = dataclasses.replace(tuned, **{f: getattr(tuned, f)[keep] for f in (
        'lines', 'voltage', 'thrust', 'speed', 'current')})
    calibration = cal.calibrate([result.runs[0], result.runs[1], sparse])
    warning = next(w for w in calibration.warnings if 'points past the dead zone' in w)
    assert 'only 3 reverse points' in warning and '95 % confidence' in warning
    assert "run 'tuned'" in warning


def test_runs_of_several_files_get_unique_labels(virtual_fits):
    _, result, _, _ = virtual_fits['sway_bow']
    first = [dataclasses.replace(r, source='day1.csv') for r in result.runs]
    # day 2 repeats the tuned sweep (its own readings: the same data twice is refused)
    second = [dataclasses.replace(r, source='day2.csv', speed=r.speed * 1.001)
              for r in result.runs[2:]]
    calibration = cal.calibrate(first + second)
    labels = [f.run.title for f in calibration.runs]
    assert labels == ['low_gain', 'high_gain', 'day1:tuned', 'day2:tuned']
    assert calibration.default_run() is None  # two 'tuned' runs: the user must choose
    with pytest.raises(rig_data.RigDataError, match='given twice'):
        cal.calibrate(first + first)


# --------------------------------------------------------------------------- honest fits

needs_thruster_data = pytest.mark.skipif(not THRUSTER_DATA.is_dir(),
                                         reason=f'{THRUSTER_DATA} not present')


def _t200_as_rig_csv() -> str:
    """The Blue Robotics T200 tables as a new user converts them to the rig format (PWM
    1100..1900 us -> -10..+10 V, one run per supply, current and speed signed)."""
    from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table
    rows = []
    for s in (10, 12, 16, 20):
        t = read_bluerobotics_table(THRUSTER_DATA / f'T200_{s}V.csv')
        v = (t.pwm_us - 1500.0) / 40.0
        rows += [f'supply_{s}V,1.0,0.0,{x:.2f},{th:.3f},{w:.3f},{i:.4f}' for x, th, w, i in
                 zip(v, t.thrust_n, t.speed_rad_s, t.current_a * np.sign(v))]
    return _csv(rows)


@needs_thruster_data
def test_t200_data_has_no_current_limit_and_the_lines_are_named_the_wrong_model():
    calibration = cal.calibrate(rig_data.parse_rig_csv(_t200_as_rig_csv(), 't200.csv'))
    assert calibration.model.current_limit is None and calibration.tuning.gain is None
    assert not any(fit.amplifier.on_limit.any() for fit in calibration.runs)
    curve_warnings = [w for w in calibration.warnings if 'is a curve, not the paper' in w]
    assert len(curve_warnings) == 8  # every run, both directions
    assert all('ESC model' in w for w in curve_warnings)
    errors = cal.thrust_errors(calibration.model, calibration.run('supply_16V'))
    assert 5.0 < errors['forward'].max_percent < 20.0  # the lines' real error, in % of max
    assert errors['forward'].max_thrust_n == pytest.approx(51.44, abs=0.01)


@needs_rig_data
def test_goodness_of_fit_on_the_sauvim_rig_in_newtons_and_percent():
    calibration, _ = _rig('large_thruster_rig')
    for fit in calibration.runs:
        for e in cal.thrust_errors(calibration.model, fit).values():
            assert e.max_percent < 3.0 and e.rms_n < 2.5  # noise 1.5 N, one sigma
    assert not any('is a curve' in w for w in calibration.warnings)


def test_duplicated_rows_and_runs_are_refused(virtual_fits):
    text = _csv(['low,1.0,0.0,1.0,25.0,22.8,1.2', 'low,1.0,0.0,2.0,35.0,30.1,2.2',
                 'low,1.0,0.0,1.0,25.0,22.8,1.2'])
    with pytest.raises(rig_data.RigDataError, match='duplicated row.*at line 2') as err:
        rig_data.parse_rig_csv(text, 'dup.csv')
    assert err.value.line == 4
    _, result, _, _ = virtual_fits['sway_bow']
    again = dataclasses.replace(result.runs[2], name='tuned_again')
    same = "'tuned_again' holds the same points as run 'tuned'"
    with pytest.raises(rig_data.RigDataError, match=same):
        cal.calibrate([*result.runs, again])


def test_spread_words_match_the_numbers(virtual_fits):
    _, _, calibration, _ = virtual_fits['sway_bow']
    model = calibration.model
    assert cal.curve_verdict(model).startswith('yes (runs differ by at most')
    wide = dataclasses.replace(model, curve_spread={'forward': 0.056, 'reverse': 0.01})
    words = cal.curve_verdict(wide)
    assert words.startswith('yes within the noise') and 'forward beyond the 5 % tolerance' in words
    assert cal.curve_verdict(dataclasses.replace(wide, one_curve=False)).startswith('NO')
