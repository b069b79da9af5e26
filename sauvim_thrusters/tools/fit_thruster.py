"""fit_thruster: identify a thruster and tune its amplifier from test-rig sweeps.

The paper's procedure (Fig. 4-6) as a tool: read rig CSV files (a low-gain, a
high-gain and a tuned sweep), report per run and direction the slopes, dead zone,
offset bias, current limit and maximum thrust, the thrust coefficients against
w|w| with the check that every gain gives one curve, and the tuning recommendation;
write the thruster's ``thrusters.<name>.*`` parameters for the allocator and the
estimator, and (with matplotlib) Fig. 5- and Fig. 6-style plots.

ESC thrusters (T200 class): Blue Robotics bench tables (one per supply voltage, as the vendor
publishes them) are recognised by their header and fitted with the ESC model (esc_fit):
``--supply-voltage`` is the vehicle's nominal supply for the YAML.

Exit codes: 0 done (warnings on stderr), 2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ..identification import esc_report
from ..identification.bluerobotics_table import read_bluerobotics_table
from ..identification.calibration import (CURVE_TOLERANCE, DIRECTIONS, Calibration, calibrate,
                                          curve_verdict, thrust_errors)
from ..identification.esc_fit import fit_esc, tables_from_rig_csv
from ..models.esc_model import PwmMap
from ..identification.rig_data import COLUMNS, RigDataError, read_rig_csv
from ..identification.tuning_report import (ConfigModel, compare_with_config, config_model,
                                            limit_voltage, reaches_limit, report,
                                            snippet_parameters, snippet_yaml)
from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.params_file import read_params_file

PROG = 'fit_thruster'


class UsageError(Exception):
    """A bad option or a result that cannot be written; exit code 2."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description='Fit a thruster\'s thrust-voltage lines, dead zone, offset bias, current '
                    'limit and thrust coefficients from test-rig CSV files (columns '
                    + ', '.join(COLUMNS) + '; thrust_N empty where the force '
                    'sensor cannot read), recommend the amplifier tuning, and write the '
                    'thruster\'s parameters in the thrusters.<name>.* format of '
                    'config/sauvim.yaml.',
        epilog='The YAML snippet is a ROS 2 params file: give it after the main config '
               '(--params-file config/sauvim.yaml --params-file <snippet>) or let '
               '--merged-output write a full copy of the config with it; thruster_curve '
               'reads it alone or after the config (thruster_curve config/sauvim.yaml '
               '<snippet> --thruster NAME ...). Exit code 2 on bad input, with nothing '
               'written.')
    p.add_argument('csv', nargs='+', help='rig CSV file(s); runs of all files are fitted '
                                          'together (same thruster). Or Blue Robotics bench '
                                          'tables (PWM, RPM, Current, Voltage, Force), one '
                                          'per supply voltage: the ESC model')
    p.add_argument('--thruster', metavar='NAME',
                   help='thruster name for the YAML (thrusters.NAME.*); needed by --yaml, '
                        '--config and --merged-output. ESC: NAME,NAME,... gives the same '
                        'model to several thrusters')
    p.add_argument('--model', choices=('lines', 'esc'),
                   help="the model to fit: 'lines' (the paper's current-mode amplifier) or "
                        "'esc' (open-loop ESC); default: esc for Blue Robotics tables, lines "
                        'for rig CSV files (an ESC rig CSV has a supply_voltage_V column)')
    p.add_argument('--supply-voltage', type=float, metavar='V',
                   help='ESC: the nominal supply voltage the YAML sets (the vehicle battery)')
    p.add_argument('--pwm', type=float, nargs=3, default=(1500.0, 1900.0, 1100.0),
                   metavar=('NEUTRAL', 'FORWARD', 'REVERSE'),
                   help='ESC: the bench ESC\'s pulse widths (us) at stop, full forward and full '
                        'reverse throttle (default: %(default)s)')
    p.add_argument('--run', metavar='LABEL',
                   help="run whose amplifier setting the config describes (default: 'tuned', "
                        'or the only run)')
    p.add_argument('--yaml', metavar='PATH', help='write the thruster\'s params snippet here')
    p.add_argument('--config', metavar='PATH',
                   help='compare the fit with this params file\'s thruster (fields and '
                        'voltages) and check that the merged config is valid')
    p.add_argument('--merged-output', metavar='PATH',
                   help='write a copy of --config with the fitted fields merged in')
    p.add_argument('--plots', metavar='DIR',
                   help='write NAME_thrust_voltage.png (Fig. 5) and NAME_thrust_speed.png '
                        '(Fig. 6) here; needs matplotlib (without it: a warning, no plots)')
    p.add_argument('--json', action='store_true',
                   help='print the results as JSON instead of the summary')
    p.add_argument('--curve-tolerance', type=float, default=CURVE_TOLERANCE,
                   metavar='FRACTION',
                   help='runs lie on one thrust/w|w| curve when their k differ by less than '
                        'this (or than 3 sigma; default %(default)s)')
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except (RigDataError, UsageError) as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        if args.json:
            detail = err.to_dict() if isinstance(err, RigDataError) else {'problem': str(err)}
            print(json.dumps({'error': detail}, indent=2))
        return 2


def _is_bench_table(path: str) -> bool:
    try:
        with open(path, encoding='utf-8-sig') as f:
            header = f.readline()
    except (OSError, UnicodeDecodeError):
        return False  # read_rig_csv reports it
    return 'pwm' in header.lower() and 'rpm' in header.lower()


def _run(args) -> int:
    bench = [_is_bench_table(path) for path in args.csv]
    if any(bench) and not all(bench):
        raise UsageError('give either Blue Robotics bench tables or rig CSV files, not both')
    model_kind = args.model or ('esc' if all(bench) else 'lines')
    if model_kind == 'esc':
        return _run_esc(args, bench_tables=all(bench))
    if all(bench):
        raise UsageError("bench tables have no amplifier runs: the paper's lines are fitted "
                         'from rig CSV files (use --model esc, the default for these tables)')
    wants_config = args.yaml or args.config or args.merged_output
    if wants_config and not args.thruster:
        raise UsageError('--yaml, --config and --merged-output need --thruster NAME')
    if args.merged_output and not args.config:
        raise UsageError('--merged-output needs --config (the params file to copy)')
    if not 0.0 < args.curve_tolerance < 1.0:
        raise UsageError(f'--curve-tolerance must be in (0, 1), got {args.curve_tolerance:g}')
    runs = [run for path in args.csv for run in read_rig_csv(path)]
    cal = calibrate(runs, curve_tolerance=args.curve_tolerance)
    fit = _chosen_run(cal, args.run, required=bool(wants_config))
    model = config_model(cal, fit) if fit is not None else None
    comparison = None
    if args.config:
        comparison = _against_config(args.config, args.thruster, model)
    outputs: dict[str, bytes] = {}
    if args.yaml:
        outputs[args.yaml] = snippet_yaml(args.thruster, model, _provenance(args, fit)).encode()
    if args.merged_output:
        header = [f'{args.config} with thrusters.{args.thruster}.* replaced by {PROG}',
                  *_provenance(args, fit)]
        outputs[args.merged_output] = merged_config_text(args.config, args.thruster, model,
                                                         header).encode()
    plot_warning = None
    if args.plots:
        try:
            name = args.thruster or Path(args.csv[0]).stem
            for filename, data in render_plots(cal, model, name).items():
                outputs[str(Path(args.plots) / filename)] = data
        except ImportError:
            plot_warning = ('matplotlib is not installed, so no plots were written '
                            '(pip install matplotlib)')
    warnings = list(cal.warnings) + ([plot_warning] if plot_warning else [])
    for warning in warnings:
        print(f'{PROG}: warning: {warning}', file=sys.stderr)
    written = _write(outputs)
    if args.json:
        doc = report(cal, model)
        doc['warnings'] = warnings
        doc['thruster'] = args.thruster
        doc['comparison'] = comparison
        doc['written'] = written
        print(json.dumps(doc, indent=2))
    else:
        print(summary(cal, model, args.thruster, comparison, written))
    return 0


def _run_esc(args, bench_tables: bool) -> int:
    names = [n.strip() for n in (args.thruster or '').split(',') if n.strip()]
    if (args.yaml or args.merged_output) and not names:
        raise UsageError('--yaml and --merged-output need --thruster NAME[,NAME...]')
    if args.merged_output and not args.config:
        raise UsageError('--merged-output needs --config (the params file to copy)')
    if (args.yaml or args.merged_output or args.config) and args.supply_voltage is None:
        raise UsageError('an ESC thruster\'s YAML needs --supply-voltage V (the nominal '
                         'supply of the vehicle, e.g. 16 for a 4S battery)')
    try:
        pwm = PwmMap(*args.pwm)
    except ValueError as err:
        raise UsageError(f'--pwm: {err}') from None
    if bench_tables:
        tables = [read_bluerobotics_table(path, neutral_us=pwm.neutral) for path in args.csv]
    else:
        tables = [t for path in args.csv for t in tables_from_rig_csv(path, pwm)]
    fit = fit_esc(tables, pwm)
    supply = args.supply_voltage if args.supply_voltage is not None else float(
        np.median(fit.curve.supply_voltages))
    lo, hi = fit.curve.supply_range
    bounded, clamped = fit.curve.bounded_supply(supply)
    if clamped:
        raise UsageError(f'--supply-voltage {supply:g} V is outside what the tables cover '
                         f'({lo:g}-{hi:g} V measured, extrapolated up to '
                         f'{abs(bounded - supply):g} V less)')
    warnings = list(fit.warnings)
    better = esc_report.better_model_warning(fit)
    if better:
        warnings.append(better)
    provenance = [f'{PROG} {" ".join(args.csv)} --thruster {args.thruster} '
                  f'--supply-voltage {supply:g}',
                  'ESC model fitted on the bench tables; see docs/esc_thrusters.md']
    outputs: dict[str, bytes] = {}
    if args.yaml:
        outputs[args.yaml] = esc_report.snippet_yaml(names, fit, supply, provenance).encode()
    if args.config:
        try:
            text = esc_report.merged_config_text(args.config, names, fit, supply, provenance)
        except esc_report.MergeError as err:
            raise UsageError(str(err)) from None
        if args.merged_output:
            outputs[args.merged_output] = text.encode()
    if args.plots:
        try:
            name = names[0] if names else Path(args.csv[0]).stem
            for filename, data in esc_report.render_plots(fit, name).items():
                outputs[str(Path(args.plots) / filename)] = data
        except ImportError:
            warnings.append('matplotlib is not installed, so no plots were written '
                            '(pip install matplotlib)')
    for warning in warnings:
        print(f'{PROG}: warning: {warning}', file=sys.stderr)
    written = _write(outputs)
    if args.json:
        doc = esc_report.report(fit, supply)
        doc.update(warnings=warnings, thruster=names or None, written=written)
        print(json.dumps(doc, indent=2))
    else:
        print(esc_report.summary(fit, names, supply, written))
    return 0


def _chosen_run(cal: Calibration, label: str | None, required: bool):
    labels = [f.run.title for f in cal.runs]
    if label is not None:
        if label not in labels:
            raise UsageError(f"no run '{label}' (runs: {', '.join(labels)})")
        return cal.run(label)
    fit = cal.default_run()
    if fit is None and required:
        raise UsageError(f"several runs and none is called 'tuned': choose the one the config "
                         f"describes with --run ({', '.join(labels)})")
    return fit


def _against_config(path: str, name: str, model: ConfigModel):
    try:
        params = read_params_file(path, 'allocator_node')
        old = SystemConfig.from_parameters(params)
    except (ConfigError, OSError) as err:
        raise UsageError(f'{path}: {err}') from None
    if name not in old.names:
        raise UsageError(f"{path} has no thruster '{name}' (thrusters: {', '.join(old.names)})")
    try:
        new = SystemConfig.from_parameters({**params, **snippet_parameters(name, model)})
    except ConfigError as err:
        raise UsageError(f'the fitted model does not fit into {path}: {err}') from None
    return compare_with_config(model, old, new, name)


def merged_config_text(path: str, name: str, model: ConfigModel, header: list[str]) -> str:
    """A copy of the params file with the thruster's fields replaced in every section that
    sets them (comments of the original are not kept)."""
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    found = False
    for block in doc.values():
        params = block.get('ros__parameters') if isinstance(block, dict) else None
        if not isinstance(params, dict):
            continue
        thrusters = params.get('thrusters')
        if isinstance(thrusters, dict) and isinstance(thrusters.get(name), dict):
            thrusters[name].update(model.fields)
            found = True
        for key in model.fields:  # flat keys, as ROS also accepts them
            flat = f'thrusters.{name}.{key}'
            if flat in params:
                params[flat] = model.fields[key]
                found = True
    if not found:
        raise UsageError(f'{path}: no section sets thrusters.{name}; give the snippet as a '
                         'second --params-file instead')
    text = ''.join(f'# {line}\n' for line in header) + yaml.safe_dump(
        doc, sort_keys=False, default_flow_style=None, width=99)
    with tempfile.TemporaryDirectory() as tmp:  # check what each node would read
        check = Path(tmp) / 'merged.yaml'
        check.write_text(text, encoding='utf-8')
        for node in ('allocator_node', 'estimator_node', 'thruster_driver_node'):
            flat = read_params_file(str(check), node)
            wrong = [k for k, v in snippet_parameters(name, model).items() if flat.get(k) != v]
            if wrong:
                raise UsageError(f'{path}: {node} would not read the merged {wrong[0]}; merge '
                                 'the snippet by hand')
    return text


def _provenance(args, fit) -> list[str]:
    return [f'{PROG}: thruster {args.thruster}, run {fit.run.title} '
            f'(gain {fit.gain:.4g} A/V) of ' + ', '.join(args.csv),
            'values: the model of all runs at this run\'s amplifier setting; +- is the 95 % '
            'confidence']


def _write(outputs: dict[str, bytes]) -> list[str]:
    written = []
    for path, data in outputs.items():
        try:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_bytes(data)
        except OSError as err:
            raise UsageError(f'cannot write {path}: {err.strerror or err}') from None
        written.append(path)
    return written


# --------------------------------------------------------------------------- summary


def _pm(value: float, ci: float, digits: int) -> str:
    if ci is None or not math.isfinite(ci):
        return f'{value:.{digits}f} (confidence unknown)'
    return f'{value:.{digits}f} +- {ci:.2g}'


def summary(cal: Calibration, model: ConfigModel | None, thruster: str | None,
            comparison: dict | None, written: list[str]) -> str:
    out = []
    files = list(dict.fromkeys(f.run.source for f in cal.runs))
    points = sum(len(f.run.voltage) for f in cal.runs)
    out.append(f'{PROG}: {len(cal.runs)} run(s), {points} points from {", ".join(files)}')
    out.append('(+- is the 95 % confidence; lines through the shaft speed times k, the direct '
               'thrust-voltage fit in [brackets])')
    for fit in cal.runs:
        out += _run_summary(cal, fit)
    out += _model_summary(cal)
    if model is not None:
        name = thruster or '<name>'
        out.append('')
        out.append(f'Config (run {model.run}: the shared model at its amplifier setting) -> '
                   f'thrusters.{name}.*')
        for key, value in model.fields.items():
            ci = model.uncertainty[key]
            note = f'  +- {ci:.2g}' if math.isfinite(ci) else ''
            out.append(f'  {key:22s} {value:<12g}{note}')
    if comparison is not None:
        out += _comparison_summary(comparison)
    for path in written:
        out.append(f'wrote {path}')
    return '\n'.join(out)


def _run_summary(cal: Calibration, fit) -> list[str]:
    run = fit.run
    first, last = run.line_range
    amp = fit.amplifier
    out = ['', f"Run {run.title} ({run.source}, lines {first}-{last}, {len(run.voltage)} "
               f'points): gain {fit.gain:.4f} A/V measured ({run.gain:.4f} recorded), '
               f'offset setting {run.offset_bias:+.3f} V',
           f'  {"":8s} {"slope N/V":26s} {"zero thrust V":20s} {"max thrust N":13s} '
           'current limit']
    for d in DIRECTIONS:
        df = fit.direction(d)
        line = df.line
        direct = f'[{df.direct.slope:.3f}]' if df.direct is not None else '[-]'
        slope = f'{_pm(line.slope.value, line.slope.ci95, 3)} {direct}'
        zero = _pm(line.zero_voltage.value, line.zero_voltage.ci95, 3)
        v_lim = limit_voltage(cal, fit, d)
        if v_lim is None:
            limit = 'unknown'
        elif reaches_limit(cal, fit, d):
            n = int(np.sum(amp.on_limit & (np.sign(run.current) == line.sign)))
            limit = f'reached at {v_lim:+.2f} V ({n} points on it)'
        else:
            limit = f'not within +-10 V (at {v_lim:+.2f} V)'
        out.append(f'  {d:8s} {slope:26s} {zero:20s} {line.max_thrust:<13.1f} {limit}')
    for d, e in thrust_errors(cal.model, fit).items():
        if e is not None:
            out.append(f'  {d} goodness of fit (the model\'s line at the {e.points} thrust '
                       f'readings): {e.words()}')
    dz, shift, amp_b = fit.deadzone, fit.curve_shift, fit.amplifier_bias
    out.append(f'  dead zone {_pm(dz.value, dz.ci95, 3)} V, offset bias (curve shift) '
               f'{shift.value:+.3f} V (current: {amp_b.value:+.3f} V), friction current '
               f'{fit.friction_current.value:.3f} A')
    return out


def _model_summary(cal: Calibration) -> list[str]:
    m = cal.model
    out = ['', 'Thrust against w|w| (Fig. 6, all runs): T = k w|w|']
    for d in DIRECTIONS:
        c = m.coeff[d]
        k = m.k(d)
        out.append(f'  {d:8s} k = {k.value:.6f} +- {k.ci95:.6f} N/(rad/s)^2   R^2 {c.r2:.4f}   '
                   f'residuals rms {c.rms:.2f} N, max {c.max_abs_residual:.2f} N ({c.n} '
                   'readings)')
    per_run = []
    for fit in cal.runs:
        ks = [fit.direction(d).curve for d in DIRECTIONS]
        per_run.append(f'{fit.run.title} ' + ' / '.join(
            f'{c.k:.6f}' if c is not None else '-' for c in ks))
    out.append('  per run (forward / reverse): ' + ', '.join(per_run))
    out.append(f'  one curve whatever the gain: {curve_verdict(m)}')
    r_f, r_r = m.thrust_per_amp['forward'], m.thrust_per_amp['reverse']
    out.append('')
    out.append(f'Shared model: thrust per amp of net current {r_f.value:.3f} / {r_r.value:.3f} '
               f'N/A, friction current {_pm(m.friction_current.value, m.friction_current.ci95, 3)}'
               ' A')
    if m.current_limit is not None:
        out.append(f'  current limit {_pm(m.current_limit.value, m.current_limit.ci95, 3)} A '
                   f'({m.limit_points} points on the limit)')
    else:
        out.append('  current limit unknown: no run reaches it')
    tuning = cal.tuning
    corrections = ', '.join(f'{v:+.3f} V ({k})' for k, v in tuning.offset_corrections.items())
    out.append('')
    if tuning.gain is None:
        out.append(f'Tuning: unknown gain (no current limit seen); offset corrections '
                   f'{corrections}')
    else:
        e = tuning.expected
        out.append(f'Tuning: set the gain to {tuning.gain:.4f} A/V so the current limit falls '
                   'at +-10 V, and correct the offset bias by ' + corrections + ';')
        out.append(f'  then expect a dead zone of {tuning.deadzone:.3f} V, slopes '
                   f'{e["forward"].slope.value:.3f} / {e["reverse"].slope.value:.3f} N/V and '
                   f'{e["forward"].max_thrust:.1f} / {e["reverse"].max_thrust:.1f} N at +-10 V')
    return out


def _comparison_summary(comparison: dict) -> list[str]:
    out = ['', f'Against the config (thrusters.{comparison["thruster"]}):',
           f'  {"field":22s} {"config":>12s} {"fit":>12s} {"change":>9s}']
    for row in comparison['fields']:
        change = f'{row["change_percent"]:+.2f} %' if row['change_percent'] is not None else '-'
        out.append(f'  {row["field"]:22s} {row["config"]:12g} {row["fit"]:12g} {change:>9s}')
    out.append(f'  {"thrust N":>10s} {"config V":>10s} {"fit V":>10s} {"diff V":>9s} '
               f'{"fit error V (95 %)":>19s}')
    for row in comparison['voltages']:
        ci = row['fit_ci95']
        out.append(f'  {row["thrust"]:10.1f} {row["config_voltage"]:10.4f} '
                   f'{row["fit_voltage"]:10.4f} {row["difference"]:+9.4f} '
                   f'{(f"{ci:.4f}" if ci is not None else "-"):>19s}')
    return out


# --------------------------------------------------------------------------- plots

_MARKERS = {'low_gain': '^', 'high_gain': 'o', 'tuned': 's'}  # as the paper's Fig. 5


def render_plots(cal: Calibration, model: ConfigModel | None, name: str) -> dict[str, bytes]:
    """PNG bytes of the Fig. 5 and Fig. 6 plots; ImportError without matplotlib."""
    from matplotlib.figure import Figure  # optional dependency, no pyplot state
    return {f'{name}_thrust_voltage.png': _png(_fig5(Figure, cal, model, name)),
            f'{name}_thrust_speed.png': _png(_fig6(Figure, cal, name))}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=110)
    return buf.getvalue()


def _fig5(figure_cls, cal: Calibration, model: ConfigModel | None, name: str):
    fig = figure_cls(figsize=(9, 6.5), layout='constrained')
    ax = fig.add_subplot()
    colors = [f'C{i}' for i in range(len(cal.runs))]
    gap = _sensor_gap(cal)
    bar_heights = np.linspace(0.6 * gap, -0.6 * gap, len(cal.runs)) if len(cal.runs) > 1 \
        else np.zeros(1)
    if gap:
        ax.axhspan(-gap, gap, color='0.92', zorder=0,
                   label=f'force sensor blind band (no reading below {gap:.1f} N)')
    for fit, color in zip(cal.runs, colors):
        run = fit.run
        marker = _MARKERS.get(run.name, 'D')
        has = ~np.isnan(run.thrust)
        free = has & ~fit.amplifier.on_limit
        limited = has & fit.amplifier.on_limit
        ax.plot(run.voltage[free], run.thrust[free], marker, color=color, ms=5, ls='none',
                label=f'{run.title} (G {fit.gain:.3g} A/V)')
        ax.plot(run.voltage[limited], run.thrust[limited], marker, color=color, ms=6, ls='none',
                mfc='none')
        for d in DIRECTIONS:
            line = fit.direction(d).line
            v0, end = line.zero_voltage.value, line.end_voltage
            v = np.linspace(v0, end, 50)
            ax.plot(v, line.sign * line.slope.value * np.abs(v - v0), '-', color=color, lw=1.3)
            if line.sign * (end - v0) > 0 and abs(end) < 10.0 - 1e-6:  # plateau at the limit
                edge = 10.0 * line.sign
                ax.plot([end, edge], [line.sign * line.max_thrust] * 2, '--', color=color,
                        lw=1.0)
        # Each run's dead zone as a bar between its zero-thrust voltages, stacked in the
        # blind band so the runs do not hide each other.
        v_r, v_f = fit.reverse.line.zero_voltage.value, fit.forward.line.zero_voltage.value
        y = bar_heights[cal.runs.index(fit)]
        ax.plot([v_r, v_f], [y, y], '|-', color=color, lw=4, ms=10, solid_capstyle='butt')
        ax.annotate(f'{fit.deadzone.value:.2f} V', (max(v_f, v_r), y), xytext=(6, 0),
                    textcoords='offset points', va='center', fontsize=7, color=color,
                    bbox={'fc': 'white', 'ec': 'none', 'alpha': 0.8, 'pad': 0.5})
    ax.axvline(10.0, color='0.5', lw=0.8, ls=':')
    ax.axvline(-10.0, color='0.5', lw=0.8, ls=':')
    ax.axhline(0.0, color='0.3', lw=0.6)
    ax.axvline(0.0, color='0.3', lw=0.6)
    ax.plot([], [], 'k|-', lw=4, ms=10, label='dead zone (between the zero-thrust voltages)')
    ax.plot([], [], 'ko', mfc='none', label='on the current limit (left out of the fit)')
    ax.set_xlim(-10.8, 10.8)
    ax.set_xlabel('input voltage (V)')
    ax.set_ylabel('thrust (N)')
    title = f'{name}: output thrust vs. input voltage (cf. paper Fig. 5)'
    if model is not None:
        f = model.fields
        title += (f'\nconfig from run {model.run}: slopes {f["forward_slope"]:.2f} / '
                  f'{f["reverse_slope"]:.2f} N/V, dead zone {f["forward_deadzone"]:.3f} V, '
                  f'offset {f["voltage_offset"]:+.3f} V')
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    return fig


def _sensor_gap(cal: Calibration) -> float:
    """The smallest |thrust| the sensor read: the blind band reaches at least this far."""
    readings = np.concatenate([np.abs(f.run.thrust[~np.isnan(f.run.thrust)]) for f in cal.runs])
    return float(readings.min()) if len(readings) else 0.0


def _fig6(figure_cls, cal: Calibration, name: str):
    fig = figure_cls(figsize=(9, 7), layout='constrained')
    ax, res = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    m = cal.model
    x_all = []
    for i, fit in enumerate(cal.runs):
        run = fit.run
        has = ~np.isnan(run.thrust)
        x = run.speed[has] * np.abs(run.speed[has])
        t = run.thrust[has]
        k = np.where(x >= 0, m.coeff['forward'].k, m.coeff['reverse'].k)
        marker = _MARKERS.get(run.name, 'D')
        ax.plot(x, t, marker, color=f'C{i}', ms=5, ls='none',
                label=f'{run.title} (G {fit.gain:.3g} A/V)')
        res.plot(x, t - k * x, marker, color=f'C{i}', ms=4, ls='none')
        x_all.append(x)
    x_all = np.concatenate(x_all)
    for d, sign in (('forward', 1), ('reverse', -1)):
        c = m.coeff[d]
        top = np.max(np.abs(x_all[np.sign(x_all) == sign])) if np.any(
            np.sign(x_all) == sign) else 0.0
        xs = np.linspace(0.0, sign * top * 1.05, 20)
        ax.plot(xs, c.k * xs, 'k-' if sign > 0 else 'k--', lw=1.2,
                label=f'{d}: k = {c.k:.5f} N/(rad/s)^2, R^2 {c.r2:.4f}')
    ax.set_title(f'{name}: output thrust vs. shaft velocity squared (cf. paper Fig. 6)\n'
                 f'one curve whatever the gain: {curve_verdict(m)}', fontsize=9)
    ax.set_ylabel('thrust (N)')
    ax.axhline(0.0, color='0.3', lw=0.6)
    ax.axvline(0.0, color='0.3', lw=0.6)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    res.axhline(0.0, color='k', lw=0.8)
    res.set_ylabel('residual (N)')
    res.set_xlabel('w|w| ((rad/s)^2)')
    res.grid(True, alpha=0.3)
    return fig


if __name__ == '__main__':
    sys.exit(main())
