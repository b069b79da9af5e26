"""Why the ESC model is what it is: candidate representations of thrust(PWM, supply) judged
by leave-one-supply-out on the Blue Robotics T200 tables (fit on three supplies, predict the
held-out 12 V or 16 V table at its measured PWM inputs); errors in % of the held-out
table's max thrust, max and rms.

    python benchmarks/esc_representations.py [--data ../shared/thruster-data]
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sauvim_thrusters.identification import esc_fit  # noqa: E402
from sauvim_thrusters.identification.bluerobotics_table import read_bluerobotics_table  # noqa: E402
from sauvim_thrusters.models.esc_model import EscBank, PwmMap  # noqa: E402

SUPPLIES = (10, 12, 16, 20)


def thrust_curve(tables, sign):
    return esc_fit._thrust_curve(tables, sign)


def physical(train, held):
    """duty x supply = a w + b w^2 (resistive motor under a w^2 load), duty linear in the
    pulse past a dead band; thrust from speed by the one curve."""
    out = np.zeros(len(held.pwm_us))
    for sign in (1, -1):
        x = np.concatenate([np.abs(t.pwm_us - 1500.0) for t in train])
        side = np.concatenate([np.sign(t.pwm_us - 1500.0) for t in train]) == sign
        w = np.concatenate([np.abs(t.speed_rad_s) for t in train])
        s = np.concatenate([np.full(len(t.pwm_us), t.supply_voltage) for t in train])
        use = side & (w > 0)

        def speed(p, x, s):
            duty = np.clip((x - p[0]) / (400.0 - p[0]), 0.0, None)
            return (-p[1] + np.sqrt(p[1] ** 2 + 4.0 * p[2] * s * duty)) / (2.0 * p[2])
        p = least_squares(lambda p: speed(p, x[use], s[use]) - w[use], [20.0, 0.02, 1e-5],
                          x_scale=[10.0, 0.01, 1e-5]).x
        c2, c3 = thrust_curve(train, sign)
        mine = np.sign(held.pwm_us - 1500.0) == sign
        wp = speed(p, np.abs(held.pwm_us - 1500.0), held.supply_voltage)
        out[mine] = sign * (c2 * wp ** 2 + c3 * wp ** 3)[mine]
    return out


def _lagrange(xs, ys, at):
    out = 0.0
    for i, xi in enumerate(xs):
        weight = np.prod([(at - xj) / (xi - xj) for j, xj in enumerate(xs) if j != i])
        out = out + weight * ys[i]
    return out


def thrust_linear(train, held):
    """The thrust table interpolated linearly in the supply at each PWM."""
    lo = max((t for t in train if t.supply_voltage < held.supply_voltage),
             key=lambda t: t.supply_voltage)
    hi = min((t for t in train if t.supply_voltage > held.supply_voltage),
             key=lambda t: t.supply_voltage)
    a = (held.supply_voltage - lo.supply_voltage) / (hi.supply_voltage - lo.supply_voltage)
    return (1 - a) * lo.thrust_n + a * hi.thrust_n


def thrust_quadratic(train, held):
    """The thrust table, quadratic (Lagrange) in the supply at each PWM."""
    return _lagrange([t.supply_voltage for t in train], [t.thrust_n for t in train],
                     held.supply_voltage)


def speed_quadratic(step):
    """The package's model: the speed table on input knots, quadratic in the supply, then
    the one thrust-speed curve."""
    def predict(train, held):
        curve = esc_fit.fit_esc(train, knot_step=step, held_out=False).curve
        bank = EscBank((curve,), [held.supply_voltage])
        return np.array([bank.thrust_at([v])[0] for v in PwmMap().to_input(held.pwm_us)])
    return predict


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--data', default=str(ROOT.parent / 'shared' / 'thruster-data'))
    args = p.parse_args()
    tables = [read_bluerobotics_table(Path(args.data) / f'T200_{s}V.csv') for s in SUPPLIES]
    candidates = {
        'physical: duty x supply = a w + b w^2, T(w)': physical,
        'thrust table, linear in the supply': thrust_linear,
        'thrust table, quadratic in the supply': thrust_quadratic,
        **{f'speed on {step:g} V knots, quadratic in the supply, T(w) (package: 1 V)':
           speed_quadratic(step) for step in (0.5, 1.0, 2.0)},
    }
    print(f'{"representation":70s} {"12 V max/rms %":>15s} {"16 V max/rms %":>15s}')
    for name, predict in candidates.items():
        cells = []
        for k in (1, 2):
            held = tables[k]
            error = predict([t for j, t in enumerate(tables) if j != k], held) - held.thrust_n
            top = np.max(np.abs(held.thrust_n))
            cells.append(f'{100 * np.max(np.abs(error)) / top:6.2f} / '
                         f'{100 * np.sqrt(np.mean(error ** 2)) / top:4.2f}')
        print(f'{name:70s} {cells[0]:>15s} {cells[1]:>15s}')


if __name__ == '__main__':
    main()
