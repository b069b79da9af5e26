"""The fault detector's expected-response model (fault_detection's module doc): per thruster,
a rotor driven by the commanded amplifier input through the thruster model, stepped at a
fixed MODEL_STEP, on Python floats (the thrusters' coefficients and the drive as lists, the
state as arrays converted once per call).

The rotor, dw/dt = push(v, sgn w) - c w - a w|w|: with the paper's lines (c = 0) the push
is b (v - v_off - v_dz sgn w), so the steady speed is w|w| = (b / a)(v - v_off -+ v_dz). An
ESC thruster is an open-loop DC motor: its back-EMF through the ESC damps the rotor linearly
(c) besides the propeller's load (a w|w|), J dw/dt = (k_e^2 / R)(w_s - w) + Q(w_s) - Q(w) about
its steady speed w_s; so its push is c w_s + a w_s|w_s|, with w_s the ESC model's steady speed
at the input and the present supply (``esc_targets``), and the damping at full forward speed
c + 2 a w_max = 1 / time_constant, ESC_ELECTRICAL_DAMPING of it electrical (c). No rclpy.
"""

from __future__ import annotations

from bisect import bisect_right
from math import sqrt

import numpy as np

MODEL_STEP = 1e-3  # s, fixed integration step of the expected-response model
# Share of an ESC rotor's damping at full forward speed that is the motor's back-EMF (k_e^2 / R
# against k_e^2 / R + dQ/dw): 0.29 for the T200 plant identified from the Blue Robotics tables
# (docs/esc_plant.md). It keeps the rotor quick at low speed, where Q' vanishes.
ESC_ELECTRICAL_DAMPING = 0.3


def esc_targets(curve, supply: float) -> tuple[tuple, tuple, tuple]:
    """(input knots, steady w|w| at each, slope of w|w| per volt of segment j (knots j-1, j),
    0 first) of an ESC model at a supply: the knots' speeds are the model's
    (``EscCurve.speeds_at``, whose thrusts are the allocator's table), linear in w|w| between
    the knots (thrust goes about as w|w|, which the allocator's table takes linear)."""
    w = curve.speeds_at(curve.bounded_supply(supply)[0])
    target = w * np.abs(w)
    v = curve.input_knots
    return (tuple(v.tolist()), tuple(target.tolist()),
            (0.0, *(np.diff(target) / np.diff(v)).tolist()))


def _esc_target(v: float, inputs, targets, slopes) -> float:
    if v >= inputs[-1]:
        return targets[-1]
    if v <= inputs[0]:
        return targets[0]
    j = bisect_right(inputs, v)
    return targets[j - 1] + (v - inputs[j - 1]) * slopes[j]


def drive_state(voltage, offset, dz_fwd, dz_rev, accel_per_volt, esc):
    """(drive v - v_off, commanded: outside the dead zone so the rotor should turn, first
    step of a rotor at rest: breakaway only past static friction, push while w > 0, push
    while w < 0) for a voltage command, as lists; the voltage an array, the thrusters'
    coefficients lists, ``esc`` per thruster None (the lines) or (a_fwd, a_rev, c,
    *esc_targets).
    An ESC thruster's dead zone stays the lines' (beyond it the rotor surely turns); inside
    it the ESC may drive or not (its own dead band is narrower, and the model is not meant for
    inputs there), so the model coasts and the reading is no evidence (``fault_evidence``)."""
    drive, commanded, start, push_fwd, push_rev = [], [], [], [], []
    for v, off, dzf, dzr, pv, e in zip(voltage.tolist(), offset, dz_fwd, dz_rev,
                                       accel_per_volt, esc):
        d = v - off
        dz = dzf if d > 0.0 else dzr
        on = abs(d) > dz
        drive.append(d)
        commanded.append(on)
        if e is None:
            # d - dz sgn(d), as numpy's sign gives it (0 at 0)
            start.append(MODEL_STEP * pv * (d - dz * (1.0 if d > 0.0 else -1.0 if d < 0.0
                                                      else 0.0)) if on else 0.0)
            push_fwd.append(pv * (d - dzf))
            push_rev.append(pv * (d + dzr))
            continue
        if not on:  # the ESC may drive or not: the model coasts (and gives no evidence)
            start.append(0.0)
            push_fwd.append(0.0)
            push_rev.append(0.0)
            continue
        af, ar, c, inputs, targets, slopes = e
        target = _esc_target(v, inputs, targets, slopes)
        linear = c * (sqrt(target) if target >= 0.0 else -sqrt(-target))
        push_fwd.append(linear + af * target)
        push_rev.append(linear + ar * target)
        start.append(MODEL_STEP * (push_fwd[-1] if target > 0.0 else push_rev[-1]))
    return drive, commanded, start, push_fwd, push_rev


def model_steps(k, h, step_count, speed, angle, start, push_fwd, push_rev, a_fwd, a_rev,
                damping, held_reading, angle_ring, speed_ring, reading_ring):
    """k steps of the expected-response model (module doc) at a constant voltage, by a
    linearised implicit Euler step, stable at any speed: a moving rotor that would cross zero
    stops there, one at rest may break away. Writes each step's angle, speed and held
    reading into its ring slot; returns the last (speed, angle) as new arrays. The start,
    pushes and coefficients are lists (``drive_state``, ``FaultDetector.reconfigure``)."""
    length = angle_ring.shape[0]
    kept = min(k, length)  # the ring keeps the last `length` steps
    skip = k - kept
    h2 = 2.0 * h  # as ``2.0 * h * aw`` evaluates it: the same floats
    speeds, angles = speed.tolist(), angle.tolist()
    # every kept step, thruster by thruster: speeds, then angles (one conversion to an
    # array costs a third of one per list of columns)
    kept_speeds, kept_angles = [], []
    # thruster by thruster, the steps inside: the same arithmetic as step by step (each
    # thruster's rotor is independent), on local variables
    for i, (w, theta, st, push_forward, push_reverse, af, ar, c) in enumerate(zip(
            speeds, angles, start, push_fwd, push_rev, a_fwd, a_rev, damping)):
        column_w, column_theta = [0.0] * k, [0.0] * k
        hc = h * c
        # c = 0 (the paper's lines): x - 0*w and 1 + 0 are exact, so this is bit for bit the
        # lines' step; an ESC rotor (c > 0) adds its back-EMF damping
        for step in range(k):
            if w > 0.0:
                aw = af * w
                w_new = w + h * (push_forward - c * w - aw * w) / (1.0 + hc + h2 * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            elif w < 0.0:
                aw = ar * -w
                w_new = w + h * (push_reverse - c * w - aw * w) / (1.0 + hc + h2 * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            else:
                w = st
            theta = theta + h * w
            column_w[step] = w
            column_theta[step] = theta
        speeds[i], angles[i] = w, theta
        kept_speeds += column_w[skip:] if skip else column_w
        kept_angles += column_theta[skip:] if skip else column_theta
    if kept:
        first = (step_count + 1 + skip) % length
        if first + kept <= length:  # one block of slots: a slice, not an index array
            slots = slice(first, first + kept)
        else:
            slots = (first + np.arange(kept)) % length
        speeds_then, angles_then = np.array(kept_speeds + kept_angles).reshape(2, -1, kept)
        angle_ring[slots] = angles_then.T
        speed_ring[slots] = speeds_then.T
        reading_ring[slots] = held_reading
    return np.array(speeds), np.array(angles)
