"""sauvim_demo's plot without nodes, from a recorded run of the real Recorder: a colour of its
own per thruster, a legend on every per-thruster panel (the voltages too), commanded and
estimated thrust in panels of their own on one scale, and notes in a readable size."""

import numpy as np
import pytest

from sauvim_thrusters.demo.plot import COLOURS, TEXT_SIZE, draw, thruster_styles
from sauvim_thrusters.demo.report import SCENARIO, StepResult, Transient
from sauvim_thrusters.demo.sauvim_demo import Recorder
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, HEAVY, ROOT

matplotlib = pytest.importorskip('matplotlib')
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


@pytest.mark.parametrize('path', [CONFIG, HEAVY, ROOT / 'config' / 'bluerov2.yaml'],
                         ids=lambda p: p.name)
def test_every_thruster_has_a_colour_of_its_own(path):
    styles = thruster_styles(load_config(str(path)))
    colours = [c for c, _ in styles]
    assert len(set(colours)) == len(colours) and set(colours) <= set(COLOURS)


def test_paired_thrusters_are_solid_and_dashed():
    cfg = load_config(str(CONFIG))
    style = dict(zip(cfg.names, thruster_styles(cfg)))
    assert style['surge_port'][1] == '-' and style['surge_stbd'][1] == '--'


def recorded_run(names, steps=2, step_time=1.0):
    rec, n = Recorder(), len(names)
    t0 = 1000.0
    for i in range(int(steps * step_time * 100)):
        t = t0 + i / 100
        for key, size in (('commanded', 6), ('achieved', 6), ('estimated', 6),
                          ('cmd_thrust', n), ('estimated_thrust', n), ('shaft_speed', n),
                          ('voltage', n)):
            rec.series.setdefault(key, []).append((t, np.sin(t + np.arange(size))))
    results = []
    for k in range(steps):
        step = SCENARIO[k]
        r = StepResult(k + 1, step, t0 + k * step_time, t0 + (k + 1) * step_time, (0, 0, 0),
                       *[np.zeros(6)] * 3, *[np.zeros(n)] * 4, 0.4, {})
        r.transients = [Transient(2, -10.0, 0.4, (0.0, 0.0), ['heave_stern_port still at +7 N'
                                                             ' on its way to +15 N'] * 3)]
        results.append(r)
    return rec, results


def test_the_per_thruster_panels_each_name_every_thruster():
    cfg = load_config(str(CONFIG))
    names = list(cfg.names)
    rec, results = recorded_run(names)
    fig = draw(rec, results, names, cfg)
    try:
        by_label = {ax.get_ylabel(): ax for ax in fig.axes}
        thruster_panels = ['commanded\nthrust [N]', 'estimated\nthrust [N]\n(from shaft speed)',
                           'shaft speed\n[rad/s]', 'amplifier\ninput [V]']
        for label in thruster_panels:
            ax = by_label[label]
            assert [t.get_text() for t in ax.get_legend().get_texts()] == names, label
            lines = [ln for ln in ax.get_lines() if ln.get_linestyle() != ':']  # not step marks
            assert len(lines) == len(names)
            assert len({line.get_color() for line in lines}) == len(names)
        commanded, estimated = (by_label[label] for label in thruster_panels[:2])
        assert commanded.get_ylim() == estimated.get_ylim()
        notes = [t for t in fig.texts if t.get_text().startswith('transients')]
        assert len(notes) == 1 and notes[0].get_fontsize() >= TEXT_SIZE >= 10
        assert '(b) step 2, heave -10 N' in notes[0].get_text()
        # the notes sit below the lowest panel, whatever their length
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        lowest = min(ax.get_tightbbox(renderer).y0 for ax in fig.axes)
        assert notes[0].get_window_extent(renderer).y1 < lowest
    finally:
        plt.close(fig)
