"""The fit_thruster and virtual_rig commands, in-process, and the fitted config in the real
allocator_node executable."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from sensor_msgs.msg import JointState

from sauvim_thrusters.identification import calibration as cal
from sauvim_thrusters.identification import rig_data
from sauvim_thrusters.identification import tuning_report
from sauvim_thrusters.tools import fit_thruster
from sauvim_thrusters.tools import virtual_rig
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.vehicle.params_file import read_params_file
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import CONFIG, RIG_DATA, NodeProcess, executable, wait_until

LARGE = RIG_DATA / 'large_thruster_rig.csv'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def rig_csv(tmp_path_factory):
    """The virtual rig of surge_port, written by the virtual_rig command."""
    path = tmp_path_factory.mktemp('rig') / 'surge_port_rig.csv'
    truth = path.with_suffix('.truth.yaml')
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'surge_port',
                             '-o', str(path), '--truth', str(truth)]) == 0
    return path


def _json(capsys):
    out = capsys.readouterr().out
    return json.loads(out, parse_constant=lambda c: pytest.fail(f'{c} in the JSON'))


def test_help_explains_the_tool(capsys):
    with pytest.raises(SystemExit) as exit_:
        fit_thruster.main(['--help'])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    for word in ('thrust_N', '--yaml', '--plots', '--json', 'matplotlib', 'thrusters.'):
        assert word in text


def test_virtual_rig_writes_the_rig_csv_and_truth(rig_csv):
    runs = rig_data.read_rig_csv(rig_csv)
    assert [r.name for r in runs] == ['low_gain', 'high_gain', 'tuned']
    truth = yaml.safe_load(rig_csv.with_suffix('.truth.yaml').read_text())
    assert truth['tuned_gain'] == pytest.approx(1.2) and truth['I_max'] == 12.0


def test_virtual_rig_to_stdout_and_bad_arguments(capsys):
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'sway_bow', '--step', '2',
                             '--seed', '4']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ','.join(rig_data.COLUMNS) and len(lines) == 1 + 3 * 11
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'nope']) == 2
    assert "no thruster 'nope'" in capsys.readouterr().err
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'sway_bow',
                             '--step', '-1']) == 2
    assert 'voltage_step' in capsys.readouterr().err


def test_fit_writes_snippet_and_merged_config(rig_csv, tmp_path, capsys):
    snippet, merged = tmp_path / 's.yaml', tmp_path / 'merged.yaml'
    code = fit_thruster.main([str(rig_csv), '--thruster', 'surge_port', '--yaml', str(snippet),
                              '--config', str(CONFIG), '--merged-output', str(merged)])
    out = capsys.readouterr().out
    assert code == 0
    assert 'Tuning: set the gain to 1.20' in out and 'one curve whatever the gain: yes' in out
    assert 'Against the config (thrusters.surge_port)' in out
    params = read_params_file(str(snippet))
    assert params['thrusters.surge_port.forward_slope'] == pytest.approx(26.28, rel=0.02)
    # The merged copy is the config with only the fitted fields changed, for every node.
    original = read_params_file(str(CONFIG), 'thruster_driver_node')
    copy = read_params_file(str(merged), 'thruster_driver_node')
    changed = {k for k in original if original[k] != copy[k]}
    assert changed <= set(params) and set(copy) == set(original)
    assert all(copy[k] == v for k, v in params.items())
    load_config(str(merged), 'estimator_node')


def test_fit_draws_fig5_and_fig6(rig_csv, tmp_path, capsys):
    pytest.importorskip('matplotlib')
    plots = tmp_path / 'plots'
    assert fit_thruster.main([str(rig_csv), '--thruster', 'surge_port', '--plots',
                              str(plots)]) == 0
    out = capsys.readouterr().out
    for name in ('surge_port_thrust_voltage.png', 'surge_port_thrust_speed.png'):
        data = (plots / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20000
        assert f'wrote {plots / name}' in out


@pytest.mark.skipif(not LARGE.exists(), reason=f'{LARGE} not present')
def test_json_report_of_the_shared_rig(capsys):
    assert fit_thruster.main([str(LARGE), '--json', '--thruster', 'surge_port',
                              '--config', str(CONFIG)]) == 0
    doc = _json(capsys)
    assert [r['label'] for r in doc['runs']] == ['low_gain', 'high_gain', 'tuned']
    assert doc['tuning']['gain'] == pytest.approx(1.2, rel=0.05)
    assert doc['model']['current_limit']['value'] == pytest.approx(12.0, rel=0.05)
    assert doc['thrust_curve']['one_curve'] is True
    assert doc['thrust_curve']['forward']['k'] == pytest.approx(0.025, rel=0.03)
    tuned = doc['runs'][2]
    assert tuned['forward']['slope']['value'] == pytest.approx(26.28, rel=0.03)
    assert tuned['deadzone']['value'] == pytest.approx(0.5, abs=0.1)
    high = doc['runs'][1]
    assert high['forward']['reaches_current_limit'] is True
    assert len(high['forward']['points_on_current_limit']) >= 10
    assert doc['config']['run'] == 'tuned'
    assert set(doc['config']['fields']) == set(tuning_report.MODEL_FIELDS)
    assert len(doc['comparison']['voltages']) == 10


def test_bad_csv_exits_2_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / 'bench.csv'
    bad.write_text(','.join(rig_data.COLUMNS) + '\ntuned,1.2,0.0,1.0,25.0,22.8,1.2\n'
                   'tuned,1.2,0.0,1.5,30,fast,1.8\n')
    snippet, plots = tmp_path / 'out.yaml', tmp_path / 'plots'
    code = fit_thruster.main([str(bad), '--thruster', 'x', '--yaml', str(snippet),
                              '--plots', str(plots)])
    err = capsys.readouterr().err
    assert code == 2
    assert f'{bad}, line 3, column shaft_speed_rad_s' in err and "'fast'" in err
    assert not snippet.exists() and not plots.exists()
    assert fit_thruster.main([str(bad), '--json']) == 2
    error = json.loads(capsys.readouterr().out)['error']
    assert (error['line'], error['column']) == (3, 'shaft_speed_rad_s')


def test_unusable_options_exit_2(rig_csv, tmp_path, capsys):
    two_runs = tmp_path / 'two.csv'
    runs = [r for r in rig_data.read_rig_csv(rig_csv) if r.name != 'tuned']
    two_runs.write_text(rig_data.format_rig_csv(runs))
    snippet = tmp_path / 's.yaml'
    assert fit_thruster.main([str(two_runs), '--thruster', 'a', '--yaml', str(snippet)]) == 2
    assert '--run' in capsys.readouterr().err and not snippet.exists()
    assert fit_thruster.main([str(two_runs), '--thruster', 'a', '--yaml', str(snippet),
                              '--run', 'high_gain']) == 0
    assert read_params_file(str(snippet))['thrusters.a.voltage_offset'] == pytest.approx(
        -0.24, abs=0.03)
    assert fit_thruster.main([str(rig_csv), '--yaml', str(snippet)]) == 2
    assert '--thruster' in capsys.readouterr().err
    assert fit_thruster.main([str(rig_csv), '--thruster', 'nope', '--config', str(CONFIG)]) == 2
    assert "no thruster 'nope'" in capsys.readouterr().err
    assert fit_thruster.main([str(tmp_path / 'missing.csv')]) == 2
    assert 'missing.csv: cannot read' in capsys.readouterr().err


def test_without_matplotlib_the_fit_still_works(rig_csv, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, 'matplotlib', None)  # makes the import fail
    monkeypatch.setitem(sys.modules, 'matplotlib.figure', None)
    snippet, plots = tmp_path / 's.yaml', tmp_path / 'plots'
    assert fit_thruster.main([str(rig_csv), '--thruster', 'surge_port', '--yaml', str(snippet),
                              '--plots', str(plots)]) == 0
    captured = capsys.readouterr()
    assert 'matplotlib is not installed, so no plots were written' in captured.err
    assert snippet.exists() and not list(plots.glob('*.png'))


def test_installed_commands_run():
    for name in ('fit_thruster', 'virtual_rig'):
        done = subprocess.run([executable(name), '--help'], capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0 and 'usage:' in done.stdout, done.stderr


def test_merged_config_gives_the_original_voltages_in_allocator_node(rig_csv, tmp_path, probe):
    """Done-when 3 through the real node: the allocator started on the merged params file
    commands the voltages of the fitted model, equal to the original's within the fit's
    error."""
    merged = tmp_path / 'merged.yaml'
    assert fit_thruster.main([str(rig_csv), '--thruster', 'surge_port', '--config', str(CONFIG),
                              '--merged-output', str(merged)]) == 0
    calibration = cal.calibrate(rig_data.read_rig_csv(rig_csv))
    model = tuning_report.config_model(calibration, calibration.default_run())
    old, new = load_config(str(CONFIG)), load_config(str(merged))
    j = old.names.index('surge_port')
    node = NodeProcess('allocator_node', params_file=merged)
    try:
        probe.subscribe(JointState, 'thrusters/cmd_voltage')
        probe.subscribe(JointState, 'thrusters/cmd_thrust')
        assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0, 20), \
            node.output()
        t0 = time.monotonic()
        probe.command([150.0, 0.0, 0.0, 0.0, 0.0, 20.0], duration=1.0)
        voltage = probe.wait_for('thrusters/cmd_voltage', lambda m: abs(m.effort[j]) > 1.0,
                                 timeout=10, since=t0)
        thrust = probe.wait_for('thrusters/cmd_thrust', lambda m: abs(m.effort[j]) > 1.0,
                                timeout=10, since=t0)
        assert voltage is not None and thrust is not None, node.output()
    finally:
        assert node.stop() == 0, node.output()
    t = np.array(thrust.effort)
    v = np.array(voltage.effort)
    np.testing.assert_allclose(v, ThrusterModels.from_config(new).thrust_to_voltage(t),
                               atol=1e-9)
    v_old = ThrusterModels.from_config(old).thrust_to_voltage(t)
    line = model.lines['forward' if t[j] > 0 else 'reverse']
    assert abs(v[j] - v_old[j]) <= 3.0 * float(line.voltage_se(t[j])) + 2e-4
    others = np.arange(len(t)) != j
    np.testing.assert_allclose(v[others], v_old[others], atol=1e-9)
