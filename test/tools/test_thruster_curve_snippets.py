"""thruster_curve on what fit_thruster writes, as a user goes from the rig to the curve: the
``--yaml`` snippet alone or after the vehicle's config (merged in order, as the nodes merge
``--params-file`` arguments), and no ``--supply-voltage`` where the model does not need one
(a current-amplifier thruster) or has its own (an ESC thruster's supply_voltage)."""

import json

import pytest

from sauvim_thrusters.tools import fit_thruster, thruster_curve, virtual_rig
from support import CONFIG, THRUSTER_DATA

INPUTS = ['-8', '-2', '0', '3', '9.5']


@pytest.fixture(scope='module')
def lines_fit(tmp_path_factory):
    """The snippet and the merged config fit_thruster writes for surge_port's rig sweeps."""
    out = tmp_path_factory.mktemp('lines_fit')
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'surge_port',
                             '-o', str(out / 'rig.csv')]) == 0
    assert fit_thruster.main([str(out / 'rig.csv'), '--thruster', 'surge_port',
                              '--yaml', str(out / 'snippet.yaml'), '--config', str(CONFIG),
                              '--merged-output', str(out / 'merged.yaml')]) == 0
    return out


def _curve(capsys, *argv) -> tuple[dict, str]:
    assert thruster_curve.main([*argv, '--json']) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def test_a_lines_thruster_needs_no_supply_voltage_and_gets_no_warning(capsys):
    doc, err = _curve(capsys, str(CONFIG), '--thruster', 'surge_port', '--input-voltage',
                      *INPUTS)
    assert err == ''
    assert doc['supply_V'] is None and doc['pwm_us'] == [None] * len(INPUTS)
    assert doc['thrust_N'][2] == 0.0 and doc['thrust_N'][0] < 0.0 < doc['thrust_N'][4]
    assert thruster_curve.main([str(CONFIG), '--thruster', 'surge_port',
                                '--input-voltage', '5']) == 0
    assert 'independent of the supply voltage' in capsys.readouterr().out


def test_the_yaml_snippet_reads_alone_and_after_the_config_as_the_merged_file(
        lines_fit, capsys):
    snippet, merged = str(lines_fit / 'snippet.yaml'), str(lines_fit / 'merged.yaml')
    want, _ = _curve(capsys, merged, '--thruster', 'surge_port', '--input-voltage', *INPUTS)
    alone, err = _curve(capsys, snippet, '--thruster', 'surge_port', '--input-voltage',
                        *INPUTS)
    assert err == ''
    after, _ = _curve(capsys, str(CONFIG), snippet, '--thruster', 'surge_port',
                      '--input-voltage', *INPUTS)
    assert alone == want and after == want
    base, _ = _curve(capsys, str(CONFIG), '--thruster', 'surge_port', '--input-voltage',
                     *INPUTS)
    assert base['thrust_N'] != want['thrust_N']  # the snippet's fit, not the config's lines


def test_a_snippet_without_the_thruster_names_the_ones_it_has(lines_fit, capsys):
    assert thruster_curve.main([str(lines_fit / 'snippet.yaml'), '--thruster', 'sway_bow',
                                '--input-voltage', '1']) == 2
    assert "has no thruster 'sway_bow' (thrusters: surge_port)" in capsys.readouterr().err


@pytest.mark.skipif(not THRUSTER_DATA.is_dir(), reason=f'{THRUSTER_DATA} absent')
def test_an_esc_snippet_is_evaluated_at_its_own_supply_voltage(tmp_path, capsys):
    tables = [str(THRUSTER_DATA / f'T200_{s}V.csv') for s in (10, 12, 16, 20)]
    snippet = tmp_path / 't200.yaml'
    assert fit_thruster.main([*tables, '--thruster', 'a,b', '--supply-voltage', '14.8',
                              '--yaml', str(snippet)]) == 0
    capsys.readouterr()
    default, err = _curve(capsys, str(snippet), '--thruster', 'b', '--pwm', '1300', '1750')
    assert err == '' and default['supply_V'] == 14.8
    given, _ = _curve(capsys, str(snippet), '--thruster', 'b', '--supply-voltage', '14.8',
                      '--pwm', '1300', '1750')
    assert given == default
    higher, _ = _curve(capsys, str(snippet), '--thruster', 'b', '--supply-voltage', '18',
                       '--pwm', '1300', '1750')
    assert abs(higher['thrust_N'][1]) > abs(default['thrust_N'][1])
