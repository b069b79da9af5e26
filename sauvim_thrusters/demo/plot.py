"""sauvim_demo's plot: the loop of Fig. 7 over the scenario (matplotlib, optional).

Panels: the six wrench axes (commanded, achieved A T, estimated from shaft speeds), the
per-thruster thrust commanded and, in the panel below on the same scale, estimated from the
shaft speeds; the measured shaft speeds and the amplifier voltages. Each thruster has a
colour of its own in every per-thruster panel, named in the legend beside each; paired
thrusters (mirror images, or the two of a direction) share a hue, one solid and one dashed.
Steps are marked and labelled with their settling time; each transient is lettered and
explained under the figure.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from .report import UNITS, StepResult
from ..vehicle.geometry import AXES

# Two related hues per pair (the first solid, the second dashed), every colour different.
PAIR_COLOURS = (('tab:blue', 'tab:cyan'), ('tab:green', 'tab:olive'), ('tab:red', 'tab:orange'),
                ('tab:purple', 'tab:pink'), ('tab:brown', 'tab:gray'), ('navy', 'darkkhaki'),
                ('darkgreen', 'gold'), ('maroon', 'salmon'))
COLOURS = tuple(c for pair in PAIR_COLOURS for c in pair)
TEXT_SIZE = 10  # pt: step labels, legends and the notes under the figure


def thruster_styles(cfg) -> list[tuple[str, str]]:
    """(colour, line style) per thruster, a colour of its own (up to len(COLOURS) thrusters):
    mirror images (same direction, y negated) and otherwise the two thrusters of a direction
    share a hue, solid and dashed."""
    thrusters = list(cfg.thrusters)
    styles: list[tuple[str, str] | None] = [None] * len(thrusters)
    pairs = iter(PAIR_COLOURS * 4)
    singles = iter(COLOURS[::-1] * 4)  # from the end: a pair's hues are taken from the start

    def same(a, b):
        return np.allclose(a, b, atol=0.01)

    def pair(i, j):
        first, second = next(pairs)
        styles[i], styles[j] = (first, '-'), (second, '--')

    for i, a in enumerate(thrusters):
        for j in range(i + 1, len(thrusters)):
            b = thrusters[j]
            if styles[i] is None and styles[j] is None and same(a.direction, b.direction) \
                    and same(np.multiply(a.position, (1, -1, 1)), b.position):
                pair(i, j)
    for i, a in enumerate(thrusters):
        alike = [j for j, b in enumerate(thrusters) if styles[j] is None
                 and same(a.direction, b.direction)]
        if styles[i] is None and len(alike) == 2:
            pair(*alike)
        elif styles[i] is None:
            styles[i] = (next(singles), '-')
    return styles


def write_plot(rec, results: list[StepResult], names: list[str], path: Path, cfg=None) -> str:
    """Draw the run; the line to print (where it went, or why there is no plot)."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return '\n(matplotlib is not installed: no plot; pip install matplotlib for one)'
    if not results:
        return '\n(no step ran: no plot)'
    fig = draw(rec, results, names, cfg)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return f'\nplot written to {path}'


def draw(rec, results: list[StepResult], names: list[str], cfg=None):
    """The figure of the run (``rec`` a sauvim_demo Recorder)."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    t0, t_last = results[0].t_start, results[-1].t_end

    def series(key):
        t, v = rec.arrays(key, t0, t_last)
        return t - t0, v

    styles = thruster_styles(cfg) if cfg is not None else \
        [(COLOURS[j % len(COLOURS)], '-') for j in range(len(names))]
    notes = [f'({chr(ord("a") + k)}) step {r.number}, {tr.text()}'
             for k, (r, tr) in enumerate((r, tr) for r in results for tr in r.transients)]
    note_text = '\n'.join(textwrap.fill(n, 125, subsequent_indent='      ') for n in notes)
    note_inches = 0.19 * (note_text.count('\n') + 2) + 0.3 if notes else 0.0
    heights = [1.2] * 6 + [1.9, 1.9, 1.9, 1.6]
    panels_inches = 21.0
    fig, axes = plt.subplots(len(heights), 1, figsize=(13, panels_inches + note_inches),
                             sharex=True, gridspec_kw={'height_ratios': heights})
    t_cmd, cmd = series('commanded')
    t_ach, ach = series('achieved')
    t_est, est = series('estimated')
    for i, axis in enumerate(AXES):
        ax = axes[i]
        ax.plot(t_cmd, cmd[:, i], color='0.6', lw=3, ls='--')
        if len(t_ach):
            ax.plot(t_ach, ach[:, i], color='tab:blue', lw=1.5)
        if len(t_est):
            ax.plot(t_est, est[:, i], color='tab:orange', lw=1)
        ax.set_ylabel(f'{axis}\n[{UNITS[i]}]')
    legend = {'loc': 'upper left', 'bbox_to_anchor': (1.01, 1.0), 'fontsize': TEXT_SIZE - 1,
              'frameon': False}
    axes[0].legend([Line2D([], [], color='0.6', lw=3, ls='--'),
                    Line2D([], [], color='tab:blue', lw=1.5),
                    Line2D([], [], color='tab:orange', lw=1)],
                   ['commanded', 'achieved\n(A T of the\nallocation)',
                    'estimated from\nshaft speeds'], **legend)
    thrust_panels = (('cmd_thrust', axes[6], 'commanded\nthrust [N]'),
                     ('estimated_thrust', axes[7], 'estimated\nthrust [N]\n(from shaft speed)'),
                     ('shaft_speed', axes[8], 'shaft speed\n[rad/s]'),
                     ('voltage', axes[9], 'amplifier\ninput [V]'))
    handles = [Line2D([], [], color=c, ls=s, lw=1.5) for c, s in styles]
    for key, ax, label in thrust_panels:
        t, v = series(key)
        for j, (colour, style) in enumerate(styles):
            if len(t):
                ax.plot(t, v[:, j], color=colour, ls=style, lw=1.3)
        ax.set_ylabel(label)
        ax.legend(handles, names, **legend)
    # commanded and estimated thrust on one scale, so that the two panels compare
    low = min(axes[6].get_ylim()[0], axes[7].get_ylim()[0])
    high = max(axes[6].get_ylim()[1], axes[7].get_ylim()[1])
    for ax in axes[6:8]:
        ax.set_ylim(low, high)
    letters = iter('abcdefghijklmnopqrstuvwxyz' * 4)
    for r in results:
        start = r.t_start - t0
        for ax in axes:
            ax.axvline(start, color='0.3', lw=0.6, ls=':')
        settled = f'settled {r.settling:.1f} s' if r.settling is not None else 'not settled'
        axes[0].text(start + 0.05, 1.04, f'{r.number} {r.step.label}\n{settled}',
                     transform=axes[0].get_xaxis_transform(), fontsize=TEXT_SIZE - 1,
                     va='bottom')
        for tr in r.transients:
            axes[tr.axis].annotate(next(letters), (start + tr.after, tr.value), xytext=(6, 0),
                                   textcoords='offset points', fontsize=TEXT_SIZE + 1,
                                   fontweight='bold', color='tab:red', va='center')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlim(0, t_last - t0)
    axes[-1].set_xlabel('time [s]')
    height = panels_inches + note_inches
    fig.suptitle('sauvim_demo: the loop of Fig. 7: commanded wrench -> thrusts -> voltages -> '
                 'shaft speeds -> estimated thrusts and wrench', y=1 - 0.15 / height,
                 fontsize=TEXT_SIZE + 2)
    fig.subplots_adjust(left=0.08, right=0.83, top=1 - 1.0 / height,
                        bottom=(note_inches + 0.55) / height, hspace=0.14)
    if notes:
        fig.text(0.05, 0.15 / height, 'transients (the estimate beyond the check band, off the '
                 'way from the previous reference to the new one):\n' + note_text,
                 fontsize=TEXT_SIZE, va='bottom', family='monospace')
    return fig
