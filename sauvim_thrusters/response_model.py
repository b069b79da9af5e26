"""The fault detector's expected-response model (fault_detection's module doc): per thruster,
a rotor driven by the commanded amplifier input through the thruster model, stepped at a
fixed MODEL_STEP, on Python floats (arrays in, ``tolist()``, the loop, arrays out). No rclpy.
"""

from __future__ import annotations

import numpy as np

MODEL_STEP = 1e-3  # s, fixed integration step of the expected-response model


def drive_state(voltage, offset, dz_fwd, dz_rev, accel_per_volt):
    """(drive v - v_off, commanded: outside the dead zone so the rotor should turn, first
    step of a rotor at rest: breakaway only past static friction) for a voltage command."""
    drive = voltage - offset
    dz = np.where(drive > 0.0, dz_fwd, dz_rev)
    commanded = np.abs(drive) > dz
    start = np.where(commanded, MODEL_STEP * accel_per_volt * (drive - dz * np.sign(drive)),
                     0.0)
    return drive, commanded, start


def model_steps(k, h, step_count, speed, angle, drive, start, per_volt, dz_fwd, dz_rev,
                a_fwd, a_rev, held_reading, angle_ring, speed_ring, reading_ring):
    """k steps of the expected-response model (module doc) at a constant voltage, by a
    linearised implicit Euler step, stable at any speed: a moving rotor that would cross zero
    stops there, one at rest may break away. Writes each step's angle, speed and held
    reading into its ring slot; returns the last (speed, angle) as new arrays."""
    length = angle_ring.shape[0]
    kept = min(k, length)  # the ring keeps the last `length` steps
    speeds, angles = speed.tolist(), angle.tolist()
    speed_columns, angle_columns = [], []
    # thruster by thruster, the steps inside: the same arithmetic as step by step (each
    # thruster's rotor is independent), on local variables
    for i, (w, theta, d, st, pv, dzf, dzr, af, ar) in enumerate(zip(
            speeds, angles, drive.tolist(), start.tolist(), per_volt.tolist(),
            dz_fwd.tolist(), dz_rev.tolist(), a_fwd.tolist(), a_rev.tolist())):
        push_forward = pv * (d - dzf)
        push_reverse = pv * (d + dzr)
        column_w, column_theta = [], []
        for _ in range(k):
            if w > 0.0:
                aw = af * w
                w_new = w + h * (push_forward - aw * w) / (1.0 + 2.0 * h * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            elif w < 0.0:
                aw = ar * -w
                w_new = w + h * (push_reverse - aw * w) / (1.0 + 2.0 * h * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            else:
                w = st
            theta = theta + h * w
            column_w.append(w)
            column_theta.append(theta)
        speeds[i], angles[i] = w, theta
        speed_columns.append(column_w[k - kept:])
        angle_columns.append(column_theta[k - kept:])
    if kept:
        slots = (step_count + 1 + np.arange(k - kept, k)) % length
        angle_ring[slots] = np.array(angle_columns).T
        speed_ring[slots] = np.array(speed_columns).T
        reading_ring[slots] = held_reading
    return np.array(speeds), np.array(angles)
