"""sauvim_demo's plot: the loop of Fig. 7 over the scenario (matplotlib, optional).

Panels: the six wrench axes (commanded, achieved A T, estimated from shaft speeds), the
per-thruster thrust (commanded and estimated), the measured shaft speeds and the amplifier
voltages. Steps are marked and labelled with their settling time; each transient is
lettered and explained under the figure. Legends sit outside the
axes; paired thrusters share a colour, one solid and one dashed.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from .report import UNITS, StepResult
from ..vehicle.geometry import AXES

PAIR_COLOURS = ('tab:blue', 'tab:green', 'tab:orange', 'tab:red', 'tab:purple', 'tab:brown',
                'tab:olive', 'tab:cyan')


def thruster_styles(cfg) -> list[tuple[str, str]]:
    """(colour, line style) per thruster: mirror images (same direction, y negated) and
    otherwise the two thrusters of a direction share a colour, solid and dashed."""
    thrusters = list(cfg.thrusters)
    styles: list[tuple[str, str] | None] = [None] * len(thrusters)
    colours = iter(PAIR_COLOURS * 4)

    def same(a, b):
        return np.allclose(a, b, atol=0.01)

    def pair(i, j):
        colour = next(colours)
        styles[i], styles[j] = (colour, '-'), (colour, '--')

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
            styles[i] = (next(colours), '-')
    return styles


def write_plot(rec, results: list[StepResult], names: list[str], path: Path, cfg=None) -> str:
    """Draw the run; the line to print (where it went, or why there is no plot)."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        from matplotlib.lines import Line2D
    except ImportError:
        return '\n(matplotlib is not installed: no plot; pip install matplotlib for one)'
    if not results:
        return '\n(no step ran: no plot)'
    t0, t_last = results[0].t_start, results[-1].t_end

    def series(key):
        t, v = rec.arrays(key, t0, t_last)
        return t - t0, v

    styles = thruster_styles(cfg) if cfg is not None else \
        [(PAIR_COLOURS[j % len(PAIR_COLOURS)], '-') for j in range(len(names))]
    heights = [1.2] * 6 + [2.2, 2.2, 1.6]
    fig, axes = plt.subplots(len(heights), 1, figsize=(13, 19), sharex=True,
                             gridspec_kw={'height_ratios': heights})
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
    axes[0].legend([Line2D([], [], color='0.6', lw=3, ls='--'),
                    Line2D([], [], color='tab:blue', lw=1.5),
                    Line2D([], [], color='tab:orange', lw=1)],
                   ['commanded', 'achieved\n(A T of the\nallocation)',
                    'estimated from\nshaft speeds'],
                   loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    panels = (('cmd_thrust', 'estimated_thrust', axes[6], 'thrust [N]'),
              (None, 'shaft_speed', axes[7], 'shaft speed\n[rad/s]'),
              (None, 'voltage', axes[8], 'amplifier\ninput [V]'))
    for faint_key, key, ax, label in panels:
        t, v = series(key)
        tf, vf = series(faint_key) if faint_key else (np.zeros(0), None)
        for j, (colour, style) in enumerate(styles):
            if len(tf):
                ax.plot(tf, vf[:, j], color=colour, ls=style, lw=3, alpha=0.3)
            if len(t):
                ax.plot(t, v[:, j], color=colour, ls=style, lw=1)
        ax.set_ylabel(label)
    handles = [Line2D([], [], color=c, ls=s, lw=1.2) for c, s in styles]
    axes[6].legend(handles + [Line2D([], [], color='0.4', lw=3, alpha=0.3),
                              Line2D([], [], color='0.4', lw=1)],
                   names + ['commanded (wide, faint)', 'estimated from\nshaft speed'],
                   loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    axes[7].legend(handles, names, loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8,
                   frameon=False)
    notes = []
    for r in results:
        start = r.t_start - t0
        for ax in axes:
            ax.axvline(start, color='0.3', lw=0.6, ls=':')
        settled = f'settled {r.settling:.1f} s' if r.settling is not None else 'not settled'
        axes[0].text(start + 0.05, 1.04, f'{r.number} {r.step.label}\n{settled}',
                     transform=axes[0].get_xaxis_transform(), fontsize=7, va='bottom')
        for tr in r.transients:
            letter = chr(ord('a') + len(notes))
            axes[tr.axis].annotate(letter, (start + tr.after, tr.value), xytext=(6, 0),
                                   textcoords='offset points', fontsize=9, fontweight='bold',
                                   color='tab:red', va='center')
            notes.append(f'({letter}) step {r.number}, {tr.text()}')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlim(0, t_last - t0)
    axes[-1].set_xlabel('time [s]')
    fig.suptitle('sauvim_demo: the loop of Fig. 7: commanded wrench -> thrusts -> voltages -> '
                 'shaft speeds -> estimated thrusts and wrench', y=0.995)
    note_text = '\n'.join(textwrap.fill(n, 170, subsequent_indent='      ') for n in notes)
    lines = note_text.count('\n') + 2 if notes else 0
    fig.subplots_adjust(left=0.07, right=0.84, top=0.955, bottom=0.035 + 0.0072 * lines,
                        hspace=0.12)
    if notes:
        fig.text(0.07, 0.01, 'transients (the estimate beyond the check band, off the way '
                 'from the previous reference to the new one):\n' + note_text,
                 fontsize=7.5, va='bottom', family='monospace')
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return f'\nplot written to {path}'
