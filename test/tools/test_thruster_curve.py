"""fit_thruster on the Blue Robotics T200 tables and thruster_curve on its output, in-process
(no ROS): the written YAML, the CLI shapes, exit codes and the inverse check of issue 13."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from sauvim_thrusters.tools import fit_thruster
from sauvim_thrusters.tools import thruster_curve
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.models.esc_model import PwmMap
from support import THRUSTER_DATA

ROOT = Path(__file__).resolve().parents[2]
TABLES = [str(THRUSTER_DATA / f'T200_{s}V.csv') for s in (10, 12, 16, 20)]
SAUVIM = ROOT / 'config' / 'sauvim.yaml'
NAMES = ('surge_port', 'surge_stbd', 'sway_bow', 'sway_stern', 'heave_bow_port',
         'heave_bow_stbd', 'heave_stern_port', 'heave_stern_stbd')
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
pytestmark = pytest.mark.skipif(not THRUSTER_DATA.is_dir(), reason=f'{THRUSTER_DATA} absent')


@pytest.fixture(scope='module')
def esc_params(tmp_path_factory):
    """config/sauvim.yaml with every thruster a T200 on an ESC at 16 V, by fit_thruster."""
    out = tmp_path_factory.mktemp('esc') / 'sauvim_t200.yaml'
    assert fit_thruster.main([*TABLES, '--thruster', ','.join(NAMES), '--supply-voltage', '16',
                              '--config', str(SAUVIM), '--merged-output', str(out)]) == 0
    return out


def _json(capsys):
    return json.loads(capsys.readouterr().out,
                      parse_constant=lambda c: pytest.fail(f'{c} in the JSON'))


def test_fit_thruster_writes_the_esc_yaml_plots_and_json(tmp_path, capsys):
    snippet = tmp_path / 't200.yaml'
    assert fit_thruster.main([*TABLES, '--thruster', 'a,b', '--supply-voltage', '14.8',
                              '--yaml', str(snippet), '--plots', str(tmp_path), '--json']) == 0
    doc = _json(capsys)
    assert doc['model'] == 'esc' and doc['supplies_V'] == [10.0, 12.0, 16.0, 20.0]
    assert doc['current_limit'] is None and doc['recommended_gain'] is None
    assert [h['supply_V'] for h in doc['leave_one_supply_out']] == [12.0, 16.0]
    for h in doc['leave_one_supply_out']:
        assert h['forward']['max_percent'] <= 3.0 and h['forward']['rms_percent'] <= 1.5
    assert all(s['paper_lines_error']['max_percent'] > 5.0 for s in doc['per_supply'])
    thrusters = yaml.safe_load(snippet.read_text())['/**']['ros__parameters']['thrusters']
    assert set(thrusters) == {'a', 'b'}
    a = thrusters['a']
    assert a['model'] == 'esc' and a['supply_voltage'] == 14.8
    assert a['pwm'] == {'neutral': 1500.0, 'forward': 1900.0, 'reverse': 1100.0}
    assert len(a['esc']['speed_table']) == 4 * len(a['esc']['input_knots'])
    assert snippet.read_text().startswith('# fit_thruster ')  # the command that made it
    for name in ('a_thrust_voltage.png', 'a_thrust_speed.png'):
        assert (tmp_path / name).read_bytes().startswith(PNG_MAGIC)


def test_fit_thruster_esc_errors_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / 'x.yaml'
    assert fit_thruster.main([*TABLES, '--thruster', 'a', '--yaml', str(out)]) == 2
    assert 'needs --supply-voltage' in capsys.readouterr().err
    assert fit_thruster.main([TABLES[0], TABLES[0], '--thruster', 'a', '--supply-voltage', '10',
                              '--yaml', str(out)]) == 2
    err = capsys.readouterr().err
    assert 'T200_10V.csv, line 2, column Voltage (V): holds the same rows as' in err
    varying = tmp_path / 'varying.csv'
    lines = Path(TABLES[1]).read_text(encoding='utf-8').splitlines()
    lines[7] = lines[7].replace(',12,', ',12.5,')
    varying.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    assert fit_thruster.main([str(varying), '--json']) == 2
    detail = _json(capsys)['error']
    assert detail['line'] == 8 and detail['column'] == 'Voltage (V)'
    assert 'differs from 12 V' in detail['problem']
    assert fit_thruster.main([*TABLES, '--thruster', 'a', '--supply-voltage', '30',
                              '--yaml', str(out)]) == 2
    assert 'outside what the tables cover' in capsys.readouterr().err
    assert fit_thruster.main([*TABLES, '--model', 'lines']) == 2
    assert not out.exists()


def test_merged_config_loads_and_keeps_the_plant(esc_params):
    cfg = load_config(str(esc_params))
    assert all(t.esc is not None and t.esc.supply_voltage == 16.0 for t in cfg.thrusters)
    assert all(t.plant is not None for t in cfg.thrusters)  # sim.* untouched


def test_thruster_curve_json_shape_and_pwm(esc_params, capsys):
    assert thruster_curve.main([str(esc_params), '--thruster', 'sway_bow', '--supply-voltage',
                                '16', '--pwm', '1100', '1500', '1700', '1900', '--json']) == 0
    doc = _json(capsys)
    assert list(doc) == ['supply_V', 'input_V', 'pwm_us', 'thrust_N']
    assert doc['supply_V'] == 16.0
    assert doc['input_V'] == [-10.0, 0.0, 5.0, 10.0]
    assert doc['pwm_us'] == [1100.0, 1500.0, 1700.0, 1900.0]
    t = doc['thrust_N']
    assert t[1] == 0.0 and t[0] < -35.0 and 45.0 < t[3] < 56.0 and 0.0 < t[2] < t[3]


def test_thruster_curve_inverse_within_3_percent_through_the_measured_table(
        esc_params, capsys):
    """Done-when 2 through the executable: 200 thrusts at the 16 V table (a supply of the
    fit here; the held-out figure is in test_esc_model), the measured thrust at the input."""
    table = read_bluerobotics_table(TABLES[2])
    v = PwmMap().to_input(table.pwm_us)
    asked = np.linspace(table.thrust_n.min(), table.thrust_n.max(), 200)
    assert thruster_curve.main([str(esc_params), '--thruster', 'surge_port', '--supply-voltage',
                                '16', '--thrust', *map(str, asked), '--json']) == 0
    doc = _json(capsys)
    got = np.interp(doc['input_V'], v, table.thrust_n)
    assert np.max(np.abs(got - asked)) <= 0.03 * np.max(np.abs(table.thrust_n))
    assert doc['input_V'][int(np.argmin(np.abs(asked)))] == pytest.approx(0.0, abs=1.1)


def test_thruster_curve_table_warnings_and_errors(esc_params, capsys):
    assert thruster_curve.main([str(esc_params), '--thruster', 'surge_port', '--supply-voltage',
                                '25', '--thrust', '200']) == 0
    captured = capsys.readouterr()
    assert 'outside what the model covers (10-20 V measured, extrapolated to 21 V)' in \
        captured.err
    assert 'saturates' in captured.err and '10.000' in captured.out
    assert thruster_curve.main([str(SAUVIM), '--thruster', 'surge_port', '--supply-voltage',
                                '16', '--input-voltage', '5', '--json']) == 0
    doc = _json(capsys)
    assert doc['pwm_us'] == [None] and doc['thrust_N'][0] > 0.0
    for argv, words in [
        ([str(SAUVIM), '--thruster', 'nope', '--supply-voltage', '16', '--thrust', '1'],
         "no thruster 'nope'"),
        ([str(SAUVIM), '--thruster', 'surge_port', '--supply-voltage', '16', '--pwm', '1600'],
         'takes input voltages, not PWM'),
        ([str(esc_params), '--thruster', 'surge_port', '--supply-voltage', '16', '--pwm',
          '2100'], 'outside the ESC\'s pulse range 1100..1900 us'),
        ([str(esc_params), '--thruster', 'surge_port', '--supply-voltage', '16',
          '--input-voltage', '11'], 'outside the input range'),
        ([str(esc_params), '--thruster', 'surge_port', '--supply-voltage', '-1', '--thrust',
          '1'], 'must be a voltage > 0'),
        (['/nonexistent.yaml', '--thruster', 'a', '--supply-voltage', '16', '--thrust', '1'],
         'cannot read'),
    ]:
        assert thruster_curve.main(argv) == 2
        assert words in capsys.readouterr().err


def test_thruster_curve_help_without_ros():
    code = ('import sys; from sauvim_thrusters.tools import thruster_curve\n'
            'try:\n    thruster_curve.main(["--help"])\nexcept SystemExit as e:\n'
            '    assert e.code == 0\nassert "rclpy" not in sys.modules')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert '--supply-voltage' in done.stdout and '--json' in done.stdout
