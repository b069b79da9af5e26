"""virtual_rig on an ESC thruster: Blue Robotics-style tables that match the measured ones."""

import subprocess
import sys

import numpy as np
import pytest

from sauvim_thrusters.tools import virtual_rig
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table
from support import HEAVY, THRUSTER_DATA as DATA


@pytest.mark.parametrize('supply', [10, 12, 16, 20])
def test_simulated_tables_match_the_measured_ones(tmp_path, supply):
    measured_path = DATA / f'T200_{supply}V.csv'
    if not measured_path.exists():
        pytest.skip(f'no shared T200 tables at {DATA}')
    out = tmp_path / f'sim_{supply}V.csv'
    assert virtual_rig.main(['--config', str(HEAVY), '--thruster', 'front_port',
                             '--supply-voltage', str(supply), '-o', str(out)]) == 0
    header = out.read_text(encoding='utf-8').splitlines()[0]
    assert header == measured_path.read_text(encoding='utf-8').splitlines()[0]
    sim, measured = read_bluerobotics_table(out), read_bluerobotics_table(measured_path)
    np.testing.assert_array_equal(sim.pwm_us, measured.pwm_us)
    assert sim.supply_voltage == supply
    scale = np.abs(measured.thrust_n).max()
    for side in (measured.pwm_us > 1500, measured.pwm_us < 1500):
        error = sim.thrust_n[side] - measured.thrust_n[side]
        assert np.max(np.abs(error)) <= 0.05 * scale
        assert np.sqrt(np.mean(error ** 2)) <= 0.02 * scale
        assert np.sqrt(np.mean((sim.current_a - measured.current_a)[side] ** 2)) <= 2.0
    # the vendor's zeroing below 300 RPM, and signed RPM back from the reader
    assert np.all((sim.rpm == 0.0) | (np.abs(sim.rpm) >= 300.0))
    assert np.all(np.sign(sim.rpm) * np.sign(sim.pwm_us - 1500) >= 0)


def test_format_and_supply_errors_exit_2(tmp_path, capsys):
    sauvim = HEAVY.parent / 'sauvim.yaml'
    assert virtual_rig.main(['--config', str(sauvim), '--thruster', 'surge_port',
                             '--format', 'bluerobotics']) == 2
    assert '--format bluerobotics is for ESC plants' in capsys.readouterr().err
    assert virtual_rig.main(['--config', str(HEAVY), '--thruster', 'front_port',
                             '--format', 'rig']) == 2
    assert 'ESC plant' in capsys.readouterr().err
    assert virtual_rig.main(['--config', str(HEAVY), '--thruster', 'front_port',
                             '--supply-voltage', '-3']) == 2
    assert 'supply voltage must be > 0' in capsys.readouterr().err


def test_noise_option_and_stdout(tmp_path):
    run = subprocess.run([sys.executable, '-m', 'sauvim_thrusters.tools.virtual_rig', '--config',
                          str(HEAVY), '--thruster', 'front_port', '--supply-voltage', '14',
                          '--thrust-noise', '0.1', '--pwm-step', '40'],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    rows = run.stdout.splitlines()
    assert len(rows) == 1 + 21 and rows[1].startswith('1100,')
