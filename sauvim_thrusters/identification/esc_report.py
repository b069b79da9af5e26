"""The report of an ESC thruster fit (esc_fit): the ``thrusters.<name>.*`` params snippet,
the summary and JSON report with every error in N and % of max thrust, and the Fig. 5-style
(thrust against input, one curve per supply) and Fig. 6-style (thrust against w|w|, one
curve for all supplies) plots. Pure numpy (matplotlib optional); no rclpy.
"""

from __future__ import annotations

import io
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.params_file import read_params_file
from ..vehicle.thruster_config import EscConfig, esc_line_fields, esc_parameters
from .esc_fit import EscFit, speed_curve_words
from ..models.esc_model import EscBank

SUMMARY_SUPPLY = 16.0  # V: the supply whose curve the summary tabulates, when measured


def _number(x: float) -> str:
    # With a decimal point and no exponent unless tiny: ROS reads a double, PyYAML too.
    text = repr(float(x))
    return text if ('.' in text or 'e' in text or 'inf' in text or 'nan' in text) \
        else text + '.0'


def _flow(values: Sequence[float], indent: str, per_line: int = 7) -> str:
    items = [_number(round(float(v), 4) if abs(v) >= 1e-3 else float(v)) for v in values]
    if len(items) <= per_line:
        return '[' + ', '.join(items) + ']'
    rows = [', '.join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return '[' + (',\n' + indent + ' ').join(rows) + ']'


def snippet_yaml(names: Sequence[str], fit: EscFit, supply_voltage: float,
                 provenance: Sequence[str] = ()) -> str:
    """A ROS 2 params file with the ESC model of each named thruster (the same fit)."""
    esc = esc_config(fit, supply_voltage)
    params = esc_parameters('x', esc)
    lines = esc_line_fields(esc)
    out = [f'# {line}' for line in provenance]
    out += ['/**:', '  ros__parameters:', '    thrusters:']
    for name in names:
        out.append(f'      {name}:')
        group = None
        for key, value in params.items():
            field = key.split('.', 2)[2]
            head, _, leaf = field.rpartition('.')
            if head and head != group:
                out.append(f'        {head}:')
            group = head or None
            indent = ' ' * (10 if head else 8)
            text = value if isinstance(value, str) else _flow(
                value, indent + ' ' * (len(leaf) + 2)) if isinstance(value, list) \
                else _number(value)
            out.append(f'{indent}{leaf}: {text}')
        out.append(f'        max_forward_thrust: {_number(lines["max_forward_thrust"])}'
                   f'  # full throttle at {supply_voltage:g} V')
        out.append(f'        max_reverse_thrust: {_number(lines["max_reverse_thrust"])}')
    return '\n'.join(out) + '\n'


def esc_config(fit: EscFit, supply_voltage: float) -> EscConfig:
    return EscConfig(float(supply_voltage), fit.pwm, fit.curve)


def report(fit: EscFit, supply_voltage: float | None = None) -> dict:
    """Everything the ESC fit found, JSON-ready."""
    c = fit.curve
    out = {
        'model': 'esc',
        'files': [s.table.source for s in fit.supplies],
        'supplies_V': c.supply_voltages.tolist(),
        'input_knots_V': c.input_knots.tolist(),
        'thrust_curve': {'forward': list(c.forward_thrust_curve),
                         'reverse': list(c.reverse_thrust_curve),
                         'form': 'T = w|w| (c2 + c3 |w|)'},
        'per_supply': [{
            'supply_V': s.table.supply_voltage, 'file': s.table.source,
            'max_forward_thrust_N': float(s.table.thrust_n.max()),
            'max_reverse_thrust_N': float(-s.table.thrust_n.min()),
            'model_error': s.thrust.to_dict(),
            'thrust_from_speed_error': {d: e.to_dict() for d, e in s.speed_curve.items()},
            'paper_lines_error': s.lines.to_dict(),
        } for s in fit.supplies],
        'leave_one_supply_out': [{
            'supply_V': h.supply, 'file': h.source, 'forward': h.forward.to_dict(),
            'inverse': h.inverse.to_dict()} for h in fit.held_out],
        'current_limit': None,
        'recommended_gain': None,
        'warnings': list(fit.warnings),
    }
    if supply_voltage is not None:
        out['supply_voltage'] = supply_voltage
    return out


def summary(fit: EscFit, names: Sequence[str] | None, supply_voltage: float,
            written: Sequence[str]) -> str:
    c = fit.curve
    out = [f'fit_thruster: ESC thruster, {len(fit.supplies)} bench table(s) at '
           + ', '.join(f'{s:g}' for s in c.supply_voltages) + ' V: '
           + ', '.join(s.table.source for s in fit.supplies),
           'Model: shaft speed per supply on input knots (quadratic in the supply between '
           'them), thrust T = w|w| (c2 + c3 |w|):',
           f'  forward c2 {c.forward_thrust_curve[0]:.6g} N/(rad/s)^2, c3 '
           f'{c.forward_thrust_curve[1]:.4g} N/(rad/s)^3; reverse c2 '
           f'{c.reverse_thrust_curve[0]:.6g}, c3 {c.reverse_thrust_curve[1]:.4g}',
           'No current limit and no amplifier gain: an open-loop ESC has neither.', '',
           'Thrust error of the model at the measured points (goodness of fit):']
    for s in fit.supplies:
        out.append(f'  {s.table.supply_voltage:5g} V  ESC model {s.thrust.words()}')
        out.append(f'  {"":5s}    paper lines {s.lines.words()}')
    out.append('  ' + speed_curve_words(fit))
    if fit.held_out:
        out += ['', 'Leave one supply out (fit on the others, predict this one):']
        for h in fit.held_out:
            out.append(f'  {h.supply:5g} V  thrust at the measured inputs {h.forward.words()}')
            out.append(f'  {"":5s}    inverse, {h.inverse.points} thrusts: {h.inverse.words()}')
    bank = EscBank((c,), np.array([supply_voltage]))
    out += ['', f'At the nominal supply {supply_voltage:g} V: full throttle '
                f'{bank.max_forward_thrust[0]:.1f} N forward, {bank.max_reverse_thrust[0]:.1f} '
                'N reverse', f'  {"input V":>8s} {"PWM us":>7s} {"thrust N":>9s}']
    for v in (-10.0, -7.5, -5.0, -2.5, 0.0, 2.5, 5.0, 7.5, 10.0):
        out.append(f'  {v:8.1f} {float(fit.pwm.to_pwm(v)):7.0f} '
                   f'{bank.thrust_at(np.array([v]))[0]:9.2f}')
    if names:
        out.append(f'thrusters: {", ".join(names)}')
    for path in written:
        out.append(f'wrote {path}')
    return '\n'.join(out)


def better_model_warning(fit: EscFit) -> str | None:
    """Warn when the paper's lines would have fitted the data better than the ESC model."""
    lines, esc = fit.worst_lines, fit.worst
    if lines.max_percent < esc.max_percent:
        return (f"the paper's lines fit this data better (max {lines.max_percent:.1f} % of "
                f'max thrust against {esc.max_percent:.1f} % for the ESC model): is this a '
                'current-mode amplifier? Fit it with --model lines')
    return None


# --------------------------------------------------------------------------- config


class MergeError(ValueError):
    """The fit cannot be merged into a params file."""


def merged_config_text(path: str, names: list[str], fit: EscFit, supply: float,
                       header: list[str]) -> str:
    """A copy of the params file with each named thruster an ESC thruster of this fit: its
    line fields go (they are derived from the curve), its ``sim.*`` plant stays; the result
    is checked by loading it."""
    try:
        params = read_params_file(path, 'allocator_node')
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except (ConfigError, OSError) as err:
        raise MergeError(f'{path}: {err}') from None
    esc = esc_config(fit, supply)
    cfg_names = params.get('thruster_names') or []
    for name in names:
        if name not in cfg_names:
            raise MergeError(f"{path} has no thruster '{name}' (thrusters: "
                             f"{', '.join(cfg_names)})")
    derived = ('forward_slope', 'reverse_slope', 'forward_deadzone', 'reverse_deadzone',
               'voltage_offset', 'forward_thrust_coeff', 'reverse_thrust_coeff',
               'max_forward_thrust', 'max_reverse_thrust')
    for block in doc.values():
        thrusters = (block.get('ros__parameters') or {}).get('thrusters') \
            if isinstance(block, dict) else None
        if not isinstance(thrusters, dict):
            continue
        for name in names:
            entry = thrusters.get(name)
            if not isinstance(entry, dict):
                continue
            for key in derived:
                entry.pop(key, None)
            for key, value in esc_parameters(name, esc).items():
                head, _, leaf = key.split('.', 2)[2].rpartition('.')
                (entry.setdefault(head, {}) if head else entry)[leaf] = value
    text = ''.join(f'# {line}\n' for line in header) + yaml.safe_dump(
        doc, sort_keys=False, default_flow_style=None, width=99)
    try:
        SystemConfig.from_parameters(_read_params_text(text))
    except ConfigError as err:
        raise MergeError(f'the ESC model does not fit into {path}: {err}') from None
    return text


def _read_params_text(text: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        check = Path(tmp) / 'merged.yaml'
        check.write_text(text, encoding='utf-8')
        return read_params_file(str(check), 'allocator_node')


# --------------------------------------------------------------------------- plots


def render_plots(fit: EscFit, name: str) -> dict[str, bytes]:
    """PNG bytes of the Fig. 5- and Fig. 6-style plots; ImportError without matplotlib."""
    from matplotlib.figure import Figure
    return {f'{name}_thrust_voltage.png': _png(_fig5(Figure, fit, name)),
            f'{name}_thrust_speed.png': _png(_fig6(Figure, fit, name))}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=110)
    return buf.getvalue()


def _fig5(figure_cls, fit: EscFit, name: str):
    fig = figure_cls(figsize=(9, 7), layout='constrained')
    ax, res = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    v = np.linspace(-10.0, 10.0, 401)
    for i, s in enumerate(fit.supplies):
        color = f'C{i}'
        bank = EscBank((fit.curve,), np.array([s.table.supply_voltage]))
        ax.plot(s.input_v, s.table.thrust_n, '.', color=color, ms=4,
                label=f'{s.table.supply_voltage:g} V measured')
        ax.plot(v, [bank.thrust_at(np.array([x]))[0] for x in v], '-', color=color, lw=1.2,
                label=f'{s.table.supply_voltage:g} V model ({s.thrust.max_percent:.1f} % max)')
        model = np.array([bank.thrust_at(np.array([x]))[0] for x in s.input_v])
        res.plot(s.input_v, model - s.table.thrust_n, '.', color=color, ms=3)
    for h in fit.held_out:
        ax.plot([], [], ' ', label=f'held out {h.supply:g} V: {h.forward.max_percent:.1f} % '
                                   f'max, {h.forward.rms_percent:.1f} % rms')
    ax.set_title(f'{name}: thrust vs. input, one curve per supply (cf. paper Fig. 5)\n'
                 'ESC model (lines) on the bench tables (points)', fontsize=10)
    ax.set_ylabel('thrust (N)')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', fontsize=7)
    res.axhline(0.0, color='k', lw=0.8)
    res.set_ylabel('model - measured (N)')
    res.set_xlabel(f'input voltage (V; +-10 V = PWM {fit.pwm.forward:g} / {fit.pwm.reverse:g} '
                   'us)')
    res.grid(True, alpha=0.3)
    return fig


def _fig6(figure_cls, fit: EscFit, name: str):
    fig = figure_cls(figsize=(9, 7), layout='constrained')
    ax, res = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    top = 0.0
    for i, s in enumerate(fit.supplies):
        w = s.table.speed_rad_s
        x = w * np.abs(w)
        top = max(top, float(np.max(np.abs(w))))
        ax.plot(x, s.table.thrust_n, '.', color=f'C{i}', ms=4,
                label=f'{s.table.supply_voltage:g} V')
        res.plot(x, fit.curve.thrust_of_speed(w) - s.table.thrust_n, '.', color=f'C{i}', ms=3)
    w = np.linspace(-top, top, 401)
    ax.plot(w * np.abs(w), fit.curve.thrust_of_speed(w), 'k-', lw=1.2,
            label='T = w|w| (c2 + c3 |w|), all supplies')
    ax.set_title(f'{name}: thrust vs. shaft speed squared, one curve for every supply '
                 f'(cf. paper Fig. 6)\n{speed_curve_words(fit)}', fontsize=10)
    ax.set_ylabel('thrust (N)')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    res.axhline(0.0, color='k', lw=0.8)
    res.set_ylabel('curve - measured (N)')
    res.set_xlabel('w|w| ((rad/s)^2)')
    res.grid(True, alpha=0.3)
    return fig
