"""sauvim_demo's scenario, checks and explanations: pure numpy, no rclpy.

Everything printed about a step is computed here from the recorded series and the
configuration: the check band, the settling time, which thrusters compensate which
coupling (from the TCM), and what makes the transients.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..vehicle.config import SystemConfig
from ..vehicle.geometry import AXES, thruster_configuration_matrix

# The check band: every axis of the estimate within CHECK_FRACTION x |reference| + CHECK_FLOOR
# (N for forces, N m for moments; |reference| is the Euclidean norm of the six components).
CHECK_FRACTION = 0.03
CHECK_FLOOR = 2.0
# The checked value is the mean over the last AVERAGE_WINDOW of a step, and a step is held
# until the estimate has stayed in the band for that long.
AVERAGE_WINDOW = 0.5
# An axis "should stay at 0" when its reference is below this (N or N m).
ZERO_AXIS = 0.5

UNITS = ('N', 'N', 'N', 'N m', 'N m', 'N m')


@dataclass
class Step:
    title: str
    label: str  # short, for the plot
    wrench: tuple[float, ...]
    center_of_mass: tuple[float, float, float] | None = None  # set before the step
    expect_exact: bool = True


SCENARIO = (
    Step('pure surge 200 N', 'surge 200', (200, 0, 0, 0, 0, 0)),
    Step('pure sway 80 N', 'sway 80', (0, 80, 0, 0, 0, 0)),
    Step('pure heave 150 N', 'heave 150', (0, 0, 150, 0, 0, 0)),
    Step('pure yaw 60 N m', 'yaw 60', (0, 0, 0, 0, 0, 60)),
    Step('combined: surge, heave, pitch, yaw', 'combined', (120, -30, 60, 5, -20, 25)),
    Step('beyond the limits: surge 700 N', 'surge 700\n(saturates)', (700, 0, 0, 0, 0, 0),
         expect_exact=False),
    Step('heave 150 N, centre of mass 0.35 m forward (manipulator out)',
         'heave 150\nCoM forward', (0, 0, 150, 0, 0, 0), center_of_mass=(0.40, 0.0, 0.1)),
    Step('surge 200 N, centre of mass back', 'surge 200\nCoM back', (200, 0, 0, 0, 0, 0),
         center_of_mass=(0.05, 0.0, 0.1)),
)


def parse_steps(text: str) -> list[int]:
    """'1,7-8' -> [1, 7, 8] (1-based step numbers of SCENARIO); ValueError names the problem."""
    numbers: list[int] = []
    for part in text.split(','):
        part = part.strip()
        lo, _, hi = part.partition('-')
        try:
            first, last = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"'{part}' is not a step number or range") from None
        if not 1 <= first <= last <= len(SCENARIO):
            raise ValueError(f"'{part}' is outside 1-{len(SCENARIO)}")
        numbers += [n for n in range(first, last + 1) if n not in numbers]
    return numbers


def tolerance(reference: np.ndarray) -> float:
    return CHECK_FRACTION * float(np.linalg.norm(reference)) + CHECK_FLOOR


def settling_time(times: np.ndarray, estimates: np.ndarray, reference: np.ndarray,
                  t_start: float) -> float | None:
    """Seconds from ``t_start`` after which every estimate stays within the check band of
    ``reference`` on every axis; None while the latest estimate is outside it."""
    if len(times) == 0:
        return None
    outside = np.any(np.abs(estimates - reference) > tolerance(reference), axis=1)
    if outside[-1]:
        return None
    if not outside.any():
        return max(0.0, float(times[0] - t_start))
    last_out = int(np.flatnonzero(outside)[-1])
    return float(times[last_out + 1] - t_start)


def rotor_time_constant(cfg: SystemConfig, index: int, thrust: float) -> float:
    """Linearised rotor time constant at ``thrust``: J / (2 k_q w) grows as the speed drops,
    from ``time_constant`` at full forward thrust (w_max) to w_max / w times it."""
    t = cfg.thrusters[index]
    coeff = t.forward_thrust_coeff if thrust >= 0 else t.reverse_thrust_coeff
    if abs(thrust) < 0.5:
        return float('inf')  # commanded off: it spins down on drag and friction alone
    speed = np.sqrt(abs(thrust) / coeff)
    top_speed = np.sqrt(t.max_forward_thrust / t.forward_thrust_coeff)
    return t.time_constant * top_speed / speed


def tcm(cfg: SystemConfig, center_of_mass) -> np.ndarray:
    return thruster_configuration_matrix(
        np.array([t.position for t in cfg.thrusters]),
        np.array([t.direction for t in cfg.thrusters]), np.asarray(center_of_mass, float))


_LEVER_WORDS = {0: ('ahead of', 'behind'), 1: ('to port of', 'to starboard of'),
                2: ('above', 'below')}


def _lever(force_axis: int, torque_axis: int) -> tuple[int, float] | None:
    """(coordinate, sign) with moment = sign x coordinate x force for M = r x F; None for a
    force along the torque's own axis (it gives no moment about it)."""
    k, f = torque_axis - 3, force_axis
    if k == f:
        return None
    coord = 3 - k - f
    return coord, (1.0 if (k, f) in ((0, 2), (1, 0), (2, 1)) else -1.0)


def _names(names: list[str], members) -> str:
    return ', '.join(names[j] for j in members)


def coupling_line(A: np.ndarray, wrench: np.ndarray, thrusts: np.ndarray,
                  names: list[str]) -> str | None:
    """Why thrusters the command does not name run: on an axis the command leaves at 0, the
    thrusts that do the commanded work give a moment (or force) that others cancel. The
    largest such coupling, in one line, with the lever arm from the TCM; None if none."""
    contributions = A * thrusts  # 6 x n: what each thruster gives on each axis
    commanded = [i for i in range(6) if abs(wrench[i]) > ZERO_AXIS]
    workers = {j for j in range(len(names))
               if any(contributions[i, j] * wrench[i] > 1e-6 for i in commanded)}
    best = None
    for axis in (i for i in range(6) if abs(wrench[i]) <= ZERO_AXIS):
        row = contributions[axis]
        source = [j for j in workers if abs(row[j]) > 1e-6]
        cancel = [j for j in range(len(names)) if j not in workers and abs(row[j]) > 1e-6]
        total = float(row[source].sum()) if source else 0.0
        if abs(total) < 1.0 or not cancel or (best and abs(total) <= abs(best[1])):
            continue
        best = (axis, total, source, cancel)
    if best is None:
        return None
    axis, total, source, cancel = best
    force_axes = [i for i in commanded if i < 3]
    why = ''
    if axis >= 3 and len(force_axes) == 1 and (lever := _lever(force_axes[0], axis)):
        coord, sign = lever
        force = float(contributions[force_axes[0], source].sum())
        if abs(force) > 1e-6:
            offset = total / (sign * force)
            word = _LEVER_WORDS[coord][0 if offset > 0 else 1]
            why = (f' ({AXES[force_axes[0]]} {force:.0f} N acting {abs(offset):.2f} m {word} '
                   f'the centre of mass)')
    return (f'{AXES[axis]} stays 0: {_names(names, sorted(source))} give {total:+.1f} '
            f'{UNITS[axis]}{why}; {_names(names, sorted(cancel))} give '
            f'{float(contributions[axis, cancel].sum()):+.1f} {UNITS[axis]} back')


@dataclass
class Transient:
    """An excursion of the estimate, after a step change, outside the way from the previous
    reference to the new one (on an axis held at 0: any departure from 0), and its causes."""

    axis: int
    value: float  # the estimate at the peak
    after: float  # s after the step started
    way: tuple[float, float]  # previous and new reference on that axis
    causes: list[str] = field(default_factory=list)

    def text(self) -> str:
        unit = UNITS[self.axis]
        where = '' if self.way[0] == self.way[1] == 0 else \
            f' (on the way from {self.way[0]:+.0f} to {self.way[1]:+.0f} {unit})'
        return (f'{AXES[self.axis]} {self.value:+.0f} {unit} at +{self.after:.2f} s{where}: '
                + '; '.join(self.causes))


MAX_TRANSIENTS = 2  # per step, on different axes


def find_transients(cfg: SystemConfig, result: 'StepResult', previous: 'StepResult | None',
                    names: list[str]) -> list[Transient]:
    """The step's largest excursions beyond the check band (at most MAX_TRANSIENTS), with
    their causes from the data: a centre-of-mass change seen on the previous thrusts (the
    moment they give about the new centre at once), and the thrusters still far from their
    new thrust at the peak (rotor dynamics), with their share of the departure from the
    reference."""
    t, est = result.series['estimated']
    if len(t) == 0:
        return []
    ref = result.reference
    band = tolerance(ref)
    before = previous.reference if previous is not None else np.zeros(6)  # at rest
    before = np.where(np.abs(before) <= ZERO_AXIS, 0.0, before)
    target = np.where(np.abs(ref) <= ZERO_AXIS, 0.0, ref)
    lo, hi = np.minimum(before, target), np.maximum(before, target)
    excursion = np.abs(est - np.clip(est, lo, hi))  # 0 while on the way
    peaks = np.argmax(excursion, axis=0)
    axes = [i for i in np.argsort(-excursion.max(axis=0))[:MAX_TRANSIENTS]
            if excursion[peaks[i], i] > band]
    return [_explain(cfg, result, previous, names, int(i), int(peaks[i]), band,
                     (float(before[i]), float(target[i])), t, est) for i in axes]


def _explain(cfg, result, previous, names, axis, k, band, way, t, est) -> Transient:
    value = float(est[k, axis])
    tr = Transient(axis, value, float(t[k] - result.t_start), way)
    if previous is not None and result.step.center_of_mass is not None and axis >= 3:
        shift = np.asarray(previous.center_of_mass) - np.asarray(result.step.center_of_mass)
        jump = float(np.cross(shift, previous.estimated[:3])[axis - 3])
        if abs(jump) > band:
            force = int(np.argmax(np.abs(previous.estimated[:3])))
            tr.causes.append(
                f'the centre of mass moved {np.linalg.norm(shift):.2f} m before the step: the '
                f'previous thrusts ({AXES[force]} {previous.estimated[force]:.0f} N) give '
                f'{jump:+.1f} {UNITS[axis]} about the new one at once, until the rotors follow '
                'the new command')
    t_thrust, est_thrust = result.series['estimated_thrust']
    if len(t_thrust):
        at = est_thrust[int(np.argmin(np.abs(t_thrust - t[k])))]
        share = tcm(cfg, result.center_of_mass)[axis] * (at - result.cmd_thrust)
        departure = value - way[1]
        for j in np.argsort(-np.abs(share))[:2]:
            if abs(share[j]) < 0.25 * abs(departure):
                break
            goal = float(result.cmd_thrust[j])
            how = ', reversing through 0 where its rotor is slowest' if at[j] * goal < -1.0 \
                else ''
            tr.causes.append(f'{names[j]} still at {at[j]:+.0f} N on its way to {goal:+.0f} N'
                             f'{how} ({share[j]:+.0f} {UNITS[axis]} of it)')
    return tr


@dataclass
class StepResult:
    number: int
    step: Step
    t_start: float
    t_end: float
    center_of_mass: tuple[float, float, float]
    commanded: np.ndarray
    achieved: np.ndarray
    estimated: np.ndarray
    cmd_thrust: np.ndarray
    shaft_speed: np.ndarray
    estimated_thrust: np.ndarray
    voltage: np.ndarray
    settling: float | None
    series: dict  # key -> (times, values) within the step, for the transient analysis
    ok: bool = False
    problems: list[str] = field(default_factory=list)
    transients: list[Transient] = field(default_factory=list)
    slowest: tuple[str, float, float] | None = None  # thruster, settling s, time constant s

    @property
    def reference(self) -> np.ndarray:
        """What the estimate is checked against: the command, or what the allocator could
        give when the command is beyond the thrusters."""
        return self.commanded if self.step.expect_exact else self.achieved


def judge(result: StepResult) -> None:
    """Fill ``ok`` and ``problems``: the allocation exact (or, saturated, smaller than the
    command), the estimate settled and its mean within the band."""
    ref = result.reference
    band = tolerance(ref)
    err = np.abs(result.estimated - ref)
    if result.step.expect_exact and not np.allclose(result.achieved, result.commanded,
                                                    atol=1e-3):
        result.problems.append('the allocation is not exact although the command is '
                               'attainable')
    if not result.step.expect_exact and not (np.linalg.norm(result.achieved)
                                             < np.linalg.norm(result.commanded)):
        result.problems.append('the command beyond the limits was not saturated')
    if result.settling is None:
        result.problems.append(
            f'the estimate did not settle in the band within {result.t_end - result.t_start:.1f}'
            ' s')
    if np.any(err > band):
        worst = int(np.argmax(err - band))
        result.problems.append(f'{AXES[worst]} estimate {result.estimated[worst]:+.1f} is '
                               f'{err[worst]:.1f} {UNITS[worst]} off (band {band:.1f})')
    result.ok = not result.problems


def slowest_thruster(cfg: SystemConfig, result: StepResult, names: list[str]) -> None:
    """The thruster whose estimated thrust reaches its command last (within 3 % of it + 2 N),
    its settling time (inf: not settled) and its rotor time constant at the commanded thrust."""
    t, est = result.series['estimated_thrust']
    if len(t) == 0:
        return
    target = result.cmd_thrust
    outside = np.abs(est - target) > CHECK_FRACTION * np.abs(target) + CHECK_FLOOR
    best = None
    for j in range(len(names)):
        rows = np.flatnonzero(outside[:, j])
        if len(rows) == 0 or rows[-1] + 1 >= len(t):
            settle = 0.0 if len(rows) == 0 else float('inf')
        else:
            settle = float(t[rows[-1] + 1] - result.t_start)
        if best is None or settle > best[1]:
            best = (names[j], settle, rotor_time_constant(cfg, j, float(target[j])))
    result.slowest = best


def _row(label: str, values, width: int = 9) -> str:
    return f'  {label:<12}' + ''.join(f'{v:>{width}.1f}' for v in values)


def format_step(result: StepResult, total: int, names: list[str], step_time: float,
                coupling: str | None) -> str:
    step = result.step
    com = '' if step.center_of_mass is None else \
        f'  [center_of_mass -> {list(step.center_of_mass)}]'
    lines = [f'\nstep {result.number}/{total}: {step.title}{com}',
             '  ' + ' ' * 12 + ''.join(f'{a:>9}' for a in AXES) + '   (N, N m)',
             _row('commanded', result.commanded), _row('achieved', result.achieved),
             _row('estimated', result.estimated),
             f'  {"thruster":<18}{"cmd thrust N":>13}{"shaft speed rad/s":>19}'
             f'{"est. thrust N":>15}{"voltage V":>11}']
    for j, name in enumerate(names):
        lines.append(f'  {name:<18}{result.cmd_thrust[j]:>+13.1f}{result.shaft_speed[j]:>+19.1f}'
                     f'{result.estimated_thrust[j]:>+15.1f}{result.voltage[j]:>+11.2f}')
    if coupling:
        lines.append(f'  why: {coupling}')
    held = result.t_end - result.t_start
    if result.settling is not None:
        settle = f'settled in the band after {result.settling:.2f} s'
        if result.slowest is not None:
            settle += f' (slowest thruster: {_slowest_text(result.slowest)})'
    else:
        settle = 'did not settle in the band'
    if held > step_time + 0.05:
        settle += (f'; held {held:.1f} s, longer than --step-time {step_time:g} s, to wait '
                   'for it')
    lines.append(f'  {settle}')
    for tr in result.transients:
        lines.append(f'  transient: {tr.text()}')
    ref = result.reference
    what = 'the command' if step.expect_exact else 'the achieved (saturated) wrench'
    band = (f'every axis of the estimate (mean of the last {AVERAGE_WINDOW:g} s) within '
            f'{tolerance(ref):.1f} N or N m of {what} '
            f'(3 % of its norm {np.linalg.norm(ref):.1f}, plus 2)')
    verdict = 'ok' if result.ok else 'CHECK FAILED: ' + '; '.join(result.problems)
    lines.append(f'  -> {verdict}: {band}')
    return '\n'.join(lines)


def _slowest_text(slowest: tuple[str, float, float]) -> str:
    name, t_settle, tau = slowest
    settled = f'{t_settle:.2f} s' if np.isfinite(t_settle) else 'not settled'
    where = f'rotor time constant {tau:.2f} s at its thrust' if np.isfinite(tau) else \
        'commanded 0 N: spins down on drag and friction'
    return f'{name}, {settled}; {where}'


def settling_table(results: list[StepResult]) -> str:
    lines = ['\nsettling of the estimate into the check band, per step:',
             f'  {"step":<6}{"settled s":>10}  slowest thruster (its thrust within 3 % + 2 N '
             'of its command)']
    for r in results:
        settled = f'{r.settling:.2f}' if r.settling is not None else '-'
        slow = _slowest_text(r.slowest) if r.slowest is not None else ''
        lines.append(f'  {r.number:<6}{settled:>10}  {slow}')
    values = [r.settling for r in results if r.settling is not None]
    if values:
        lines.append(f'  median {np.median(values):.2f} s, longest {max(values):.2f} s: the '
                     'rotor time constant grows as the speed drops, so small thrusts settle '
                     'slowest')
    return '\n'.join(lines)
