"""Pure tests of the Blue Robotics bench-table reader: no ROS."""

import csv

import numpy as np
import pytest

from sauvim_thrusters.identification.bluerobotics_table import (KGF, BenchTable,
                                                                parse_bluerobotics_table,
                                                                read_bluerobotics_table)
from sauvim_thrusters.identification.rig_data import RigDataError
from support import THRUSTER_DATA

SUPPLIES = (10, 12, 16, 20)
needs_thruster_data = pytest.mark.skipif(not THRUSTER_DATA.is_dir(),
                                         reason=f'{THRUSTER_DATA} not present')
HEADER = (' PWM (µs), RPM, Current (A), Voltage (V), Power (W), Force (Kg f), '
          'Efficiency (g/W)')


def _table(*rows, header=HEADER):
    return header + '\n' + '\n'.join(rows) + '\n'


GOOD = ('1100,2662.12,13.6,10,136,-2.3,16.9', '1500,0,0,10,0,0,0',
        '1900,3000.5,20.1,10,201,3.1,15.4')


@needs_thruster_data
@pytest.mark.parametrize('supply', SUPPLIES)
def test_shared_tables_read_cell_for_cell(supply):
    path = THRUSTER_DATA / f'T200_{supply}V.csv'
    table = read_bluerobotics_table(path)
    rows = list(csv.reader(path.open(encoding='utf-8')))[1:]
    assert isinstance(table, BenchTable)
    assert table.source == str(path) and table.supply_voltage == supply
    assert len(table.pwm_us) == len(rows) == 201
    assert np.all(np.diff(table.pwm_us) > 0)
    for k in (0, 100, 200):  # reverse end, neutral, forward end
        pwm, rpm, current, _, _, force, _ = (float(c) for c in rows[k])
        assert table.pwm_us[k] == pwm and table.current_a[k] == current
        assert table.rpm[k] == np.sign(pwm - 1500.0) * rpm
        assert table.thrust_n[k] == pytest.approx(force * KGF, rel=1e-12)
        assert table.lines[k] == k + 2
    reverse, forward = table.pwm_us < 1500, table.pwm_us > 1500
    assert np.all(table.rpm[reverse] <= 0) and np.all(table.rpm[forward] >= 0)
    assert table.rpm.min() < -2000 and table.rpm.max() > 2000
    assert np.all(table.current_a >= 0)
    # Full forward thrust grows with the supply (the vendor's 5.25 kgf = 51.4 N at 16 V).
    assert {10: 28.7, 12: 36.4, 16: 51.4, 20: 65.9}[supply] == pytest.approx(
        table.thrust_n.max(), abs=0.05)
    assert np.allclose(table.speed_rad_s, table.rpm * 2 * np.pi / 60)


def test_neutral_pulse_sets_the_speed_sign():
    table = parse_bluerobotics_table(_table(*GOOD), 'x.csv', neutral_us=1520.0)
    assert list(np.sign(table.rpm)) == [-1.0, 0.0, 1.0]
    table = parse_bluerobotics_table(_table(*reversed(GOOD)), 'x.csv')
    assert list(table.pwm_us) == [1100.0, 1500.0, 1900.0] and list(table.lines) == [4, 3, 2]


def test_signed_rpm_that_agrees_with_the_pulse_is_accepted():
    rows = ('1100,-2662.12,13.6,10,136,-2.3,16.9',) + GOOD[1:]
    table = parse_bluerobotics_table(_table(*rows), 'x.csv')
    assert table.rpm[0] == -2662.12


def test_header_spacing_case_and_micro_sign_do_not_matter():
    header = 'pwm (us),rpm,current (a),voltage (v),force (kg f)'
    rows = [','.join(r.split(',')[:4] + [r.split(',')[5]]) for r in GOOD]
    table = parse_bluerobotics_table(_table(*rows, header=header), 'x.csv')
    assert table.thrust_n[-1] == pytest.approx(3.1 * KGF)


@pytest.mark.parametrize('text, line, column, words', [
    ('', 1, None, 'is empty'),
    (_table(header='PWM (µs), RPM, Current (A), Voltage (V)'), 1, None,
     'missing column(s) Force (Kg f)'),
    (_table(header='PWM (µs), RPM, Amps, Voltage (V), Force (Kg f)'), 1, None, "found 'Amps'"),
    (_table(header=HEADER + ', RPM'), 1, '8 (RPM)', 'appears twice'),
    (_table(), 2, None, 'no data rows'),
    (_table(GOOD[0], '1500,0,0,10,0'), 3, None, 'has 5 cells'),
    (_table(GOOD[0], '1500,zero,0,10,0,0,0'), 3, 'RPM', "non-numeric cell 'zero'"),
    (_table(GOOD[0], '1500,0,,10,0,0,0'), 3, 'Current (A)', 'empty cell'),
    (_table(GOOD[0], '1500,0,0,10,0,nan,0'), 3, 'Force (Kg f)', 'not a finite number'),
    (_table(GOOD[0], '1500,0,0,12,0,0,0'), 3, 'Voltage (V)',
     'supply voltage 12 V differs from 10 V (line 2)'),
    (_table('1100,2662,13.6,0,0,-2.3,0'), 2, 'Voltage (V)', 'must be > 0 V'),
    (_table('1.1,2662,13.6,10,0,-2.3,0'), 2, 'PWM (µs)', 'not an ESC pulse width in µs'),
    (_table(GOOD[0], '1500,150,0,10,0,0,0'), 3, 'RPM', 'RPM sign unknown'),
    (_table(GOOD[0], '1900,-3000,20,10,0,3.1,0'), 3, 'RPM', 'RPM is unsigned'),
    (_table('1100,2662,-13.6,10,0,-2.3,0'), 2, 'Current (A)', 'unsigned'),
    (_table(GOOD[0], GOOD[1], GOOD[0]), 4, 'PWM (µs)',
     'PWM 1100 µs is given twice (lines 2 and 4)'),
])
def test_bad_tables_are_rejected_naming_line_and_column(text, line, column, words):
    with pytest.raises(RigDataError) as err:
        parse_bluerobotics_table(text, 'bad.csv')
    assert err.value.source == 'bad.csv'
    assert err.value.line == line and err.value.column == column
    assert words in err.value.problem
    assert str(err.value).startswith('bad.csv')


def test_unreadable_files_are_rig_data_errors(tmp_path):
    with pytest.raises(RigDataError, match='cannot read'):
        read_bluerobotics_table(tmp_path / 'missing.csv')
    binary = tmp_path / 'binary.csv'
    binary.write_bytes(b'\xff\xfe\x00PWM')
    with pytest.raises(RigDataError, match='not a UTF-8'):
        read_bluerobotics_table(binary)
    with pytest.raises(ValueError, match='neutral_us'):
        parse_bluerobotics_table(_table(*GOOD), neutral_us=float('nan'))
