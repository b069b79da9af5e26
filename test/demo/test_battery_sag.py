"""sauvim_demo --battery-sag without nodes: the verdicts of its table and its summary in one
vocabulary, and a plot of every commanded axis over the time of the run and no longer."""

import numpy as np
import pytest

from sauvim_thrusters.demo import battery_sag as sag


def side(within, attainable, shortfall=(0.0,) * 6):
    return {'battery_V': 14.0, 'attainable': attainable, 'within': within,
            'error': [0.5, 0, 0, 0, 0, 0] if within else [9.0, 0, 0, 0, 0, 0],
            'shortfall': list(shortfall)}


def row(number, compensated, uncompensated):
    return {'step': number, 'command': [115.0, 0, 0, 0, 0, 0], 't': 1.4 * number,
            'compensated': compensated, 'uncompensated': uncompensated}


ROWS = [row(1, side(True, True), side(True, True)),
        row(2, side(True, True), side(False, True)),
        row(3, side(False, False, (10.1, 0, 0, 0, 0, 0)), side(False, True)),
        row(4, side(True, False), side(False, True))]  # saturated, yet within


def test_the_table_says_unattainable_where_the_summary_counts_it(capsys):
    sag.print_table(ROWS)
    table = capsys.readouterr().out.splitlines()[2:]
    passed, text = sag.summary(ROWS, {})
    assert passed
    assert 'NO' not in '\n'.join(table)
    assert f'{sag.UNATTAINABLE} (short 10.1 N surge)' in table[2]
    assert sag.UNATTAINABLE not in table[0] + table[1] + table[3]
    assert 'with compensation: 3 of 4 steps within 3 % + 2 N, 1 unattainable: the best the ' \
        'thrusters can give (step 3: ' in text
    assert ', 0 outside 3 % + 2 N' in text
    assert 'without compensation: 1 of those 3 steps within 3 % + 2 N' in text
    assert text.endswith('passed: no step with compensation outside 3 % + 2 N, every node '
                         'stopped cleanly')
    for line in table:  # the words the summary counts, nothing else
        verdicts = line.split('|')[5], line.split('|')[7]
        assert all(v.strip().startswith((sag.WITHIN, sag.UNATTAINABLE, sag.OUTSIDE))
                   for v in verdicts)


def test_an_attainable_step_outside_the_tolerance_fails_in_the_same_words():
    rows = ROWS + [row(5, side(False, True), side(False, True))]
    passed, text = sag.summary(rows, {})
    assert not passed
    assert ', 1 outside 3 % + 2 N (step 5)' in text and text.endswith('FAILED')
    passed, text = sag.summary(ROWS, {'compensated': [0, 1, 0]})
    assert not passed and 'nodes exited non-zero' in text


def test_the_plot_shows_every_axis_a_step_commands():
    assert [sag.AXIS_NAMES[i] for i in sag.commanded_axes()] == \
        ['surge', 'sway', 'heave', 'roll', 'yaw']  # the scenario commands no pitch


def test_the_plot_ends_with_the_last_step():
    pytest.importorskip('matplotlib')
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t0, step_time = 100.0, 1.4
    series = {'command': [(t0 + step_time * i, np.array(s, float))
                          for i, s in enumerate(sag.STEPS)]}
    t_end = t0 + step_time * len(sag.STEPS)
    times = np.arange(t0 - 1.0, t_end + 1.0, 0.01)  # data before the run and after it
    for key in sag.NAMESPACES:
        series[f'{key}:estimated_wrench'] = [(t, np.full(6, 1.0)) for t in times]
        series[f'{key}:battery_state'] = [(t, 15.0) for t in times]
    fig = sag.draw(series, t_end)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes[::2]]
        assert labels == ['surge (N)', 'sway (N)', 'heave (N)', 'roll (N m)', 'yaw (N m)',
                          'battery (V)']
        for ax in fig.axes:
            for line in ax.get_lines():
                x = np.asarray(line.get_xdata(), float)
                assert x.min() >= 0.0 and x.max() == pytest.approx(step_time * len(sag.STEPS),
                                                                   abs=0.011)
    finally:
        plt.close(fig)
