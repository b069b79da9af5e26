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
    n = speed.size
    length = angle_ring.shape[0]
    speeds, angles = speed.tolist(), angle.tolist()
    drive, start, per_volt = drive.tolist(), start.tolist(), per_volt.tolist()
    dz_fwd, dz_rev, a_fwd, a_rev = dz_fwd.tolist(), dz_rev.tolist(), a_fwd.tolist(), \
        a_rev.tolist()
    kept = min(k, length)  # the ring keeps the last `length` steps
    angle_rows, speed_rows = [], []
    for step in range(k):
        for i in range(n):
            w = speeds[i]
            if w > 0.0:
                aw = a_fwd[i] * w
                w_new = w + h * (per_volt[i] * (drive[i] - dz_fwd[i]) - aw * w) / (
                    1.0 + 2.0 * h * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            elif w < 0.0:
                aw = a_rev[i] * -w
                w_new = w + h * (per_volt[i] * (drive[i] + dz_rev[i]) - aw * w) / (
                    1.0 + 2.0 * h * aw)
                w = w_new if w_new * w > 0.0 else 0.0
            else:
                w = start[i]
            speeds[i] = w
            angles[i] = angles[i] + h * w
        if step >= k - kept:
            angle_rows.append(list(angles))
            speed_rows.append(list(speeds))
    if kept:
        slots = (step_count + 1 + np.arange(k - kept, k)) % length
        angle_ring[slots] = angle_rows
        speed_ring[slots] = speed_rows
        reading_ring[slots] = held_reading
    return np.array(speeds), np.array(angles)
