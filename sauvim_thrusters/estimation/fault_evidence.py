"""The fault detector's evidence from one Hall reading (fault_detection's module doc), thruster
by thruster on Python floats: agreement with the expected-response model, the stop, frozen,
dead-sensor and wrong-sign timers, the efficiency fit, and the thrust estimates. The decisions
(rare) are ``FaultDetector._decide``'s. No rclpy.
"""

from __future__ import annotations

import functools
import math

import numpy as np

OK, DEGRADED, FAILED, SENSOR_FAULT, REVERSED = range(5)
STAMP_SLACK = 2e-3  # s a reading's stamp may be off its sampling time
PEAK_MARGIN = 1.25  # the true peak speed may exceed what the window averages showed
# Efficiency estimate needs this much sum of dt (expected speed / top speed)^2 (s), e.g.
# 0.25 s at 20 % of the top speed (4 % of the top thrust).
EFFICIENCY_MIN_INFORMATION = 0.01
# An ESC thruster's reading counts as frozen only once the command moved this much since the
# reading took its value (5 % of full throttle: tens of rad/s, many eRPM quanta).
FROZEN_COMMAND_STEP = 0.5  # V

# The per-reading arithmetic (``evidence``, ``estimates``, and the model's in
# response_model) runs thruster by thruster on Python floats; what only these loops read
# (the evidence's running state, the model's coefficients and drive) stays in lists between
# readings, and arrays are made only of what others read (forty numpy calls on eight
# elements, or indexing numpy arrays element by element, cost several times more;
# numba-compiled loops cost less per reading but every estimator process 0.5 s of start-up
# and about 140 MB: docs/runtime.md, benchmarks/bench_detector.py).


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


def _thrust_of_speed(w: float, forward_coeff: float, reverse_coeff: float) -> float:
    """T = k w|w| of one thruster (Fig. 6)."""
    return (forward_coeff if w >= 0.0 else reverse_coeff) * w * abs(w)


def evidence(t, dt, reading, angle, angle_then, speed, speed_then, speed_ring, reading_ring,
             commanded, drive, esc, decision, previous, evidence_pending,
             asked_since, asked_sign, run_start, run_agreed, run_drive, drop_latched,
             sensor_time, stuck_time, reversed_time, sxx, sxy, low_time, efficiency,
             efficiency_known,
             healthy_time, active_speed, top_speed, thresholds):
    """The evidence of one reading (``FaultDetector._evaluate``), thruster by thruster.

    Updates the detector's own running state, lists, in place (asked_since ... low_time) and
    returns what it exposes: lists (expected, residual, band, suspect), arrays
    (by_efficiency, latched, speed, efficiency, efficiency_known, healthy_time),
    evidence_pending and whether ``_decide`` must run.
    """
    (window, timing_tolerance, speed_noise, speed_tolerance, frozen_time, command_lag,
     efficiency_window, recovered_efficiency, degraded_efficiency,
     efficiency_delay) = thresholds
    n = reading.size
    state = [asked_since, asked_sign, run_start, run_agreed, run_drive, drop_latched,
             sensor_time, stuck_time, reversed_time, sxx, sxy, low_time]
    (asked_since_, asked_sign_, run_start_, run_agreed_, run_drive_, drop_latched_,
     sensor_time_, stuck_time_, reversed_time_, sxx_, sxy_, low_time_) = state
    reading_, angle_, angle_then_ = reading.tolist(), angle.tolist(), angle_then.tolist()
    speed_, speed_then_ = speed.tolist(), speed_then.tolist()
    commanded_, drive_, esc_, decision_ = commanded, drive, esc, decision.tolist()
    previous_ = previous.tolist()
    expected = [0.0] * n
    residual = [0.0] * n
    band = [0.0] * n
    transient = [0.0] * n
    mismatch = [False] * n
    frozen = [False] * n
    suspect = [False] * n
    latched = [False] * n
    any_mismatch = False
    for i in range(n):
        expected[i] = (angle_[i] - angle_then_[i]) / window
        abs_expected = abs(expected[i])
        transient[i] = timing_tolerance * (abs(speed_[i] - speed_then_[i]) / window)
        static_band = speed_noise + speed_tolerance * abs_expected
        band[i] = static_band + transient[i]
        residual[i] = reading_[i] - expected[i]
        idle = not commanded_[i]
        # Nothing asked of an idle rotor (command inside the dead zone): the amplifier may
        # brake it (the driver's watchdog does) or it coasts, so slower than the coast-down
        # model is no evidence of anything; an idle ESC thruster (esc) may also turn.
        mismatch[i] = abs(residual[i]) > band[i] and not (
            idle and (esc_[i] or abs(reading_[i]) <= abs_expected + band[i]))
        any_mismatch = any_mismatch or mismatch[i]
        zero = reading_[i] == 0.0
        if idle and zero:
            speed_[i] = 0.0
        # since when the expectation has been beyond the band with its present sign
        asked = _sign(expected[i]) if abs_expected > static_band else 0.0
        if not (asked != 0.0 and asked == asked_sign_[i]):
            asked_since_[i] = t
        asked_sign_[i] = asked
        # A reading that stays put although it agreed when it took its value and the
        # expectation has since moved away: the sensor froze. (One that disagreed from the
        # start is a rotor that cannot follow: a degraded or current-limited thruster.)
        if reading_[i] != previous_[i]:
            run_start_[i] = t
            run_agreed_[i] = not mismatch[i]
            run_drive_[i] = drive_[i]
        # An ESC's telemetry (a quantised mean) of a steady rotor can stay exactly put: it is
        # frozen only if the command has moved since.
        frozen[i] = not zero and run_agreed_[i] and t - run_start_[i] >= frozen_time and (
            not esc_[i] or abs(drive_[i] - run_drive_[i]) > FROZEN_COMMAND_STEP)
        if zero and previous_[i] != 0.0:  # fell to zero (rare: the rings are read then)
            top = float(np.abs(speed_ring[:, i]).max())
            top_reading = float(reading_ring[:, i].max())
            peak = PEAK_MARGIN * max(top, top_reading)
            if commanded_[i] and abs(previous_[i]) > (
                    (dt + STAMP_SLACK) / window * peak + speed_noise):
                drop_latched_[i] = True
        drop_latched_[i] = drop_latched_[i] and zero
        latched[i] = drop_latched_[i]
        suspect[i] = latched[i] or (frozen[i] and mismatch[i]) or decision_[i] == SENSOR_FAULT
    if any_mismatch:
        for i in range(n):
            zero = reading_[i] == 0.0
            # the command wants the rotor turning the way the model turns it (not
            # mid-reversal); a stop or a wrong sign counts once the command has asked for
            # this speed for longer than a command may take to reach the amplifier
            driven = commanded_[i] and drive_[i] * expected[i] > 0.0
            sustained = t - asked_since_[i] >= command_lag
            m = mismatch[i]
            sensor_time_[i] = sensor_time_[i] + dt if m and (
                (zero and latched[i]) or frozen[i]) else 0.0
            stuck_time_[i] = stuck_time_[i] + dt if (
                m and sustained and zero and not latched[i] and commanded_[i]) else 0.0
            reversed_time_[i] = reversed_time_[i] + dt if (
                m and sustained and not zero and not frozen[i] and driven
                and reading_[i] * expected[i] < 0.0) else 0.0
    elif evidence_pending:
        sensor_time_[:] = [0.0] * n
        stuck_time_[:] = [0.0] * n
        reversed_time_[:] = [0.0] * n
    evidence_pending = any_mismatch

    # Efficiency: fit reading = s x expected through the origin over steady, commanded,
    # trusted readings; thrust goes with speed squared, so the efficiency is s|s|
    # (negative: the rotor turns the other way).
    decay = math.exp(-dt / efficiency_window)
    efficiency_, efficiency_known_ = efficiency.tolist(), efficiency_known.tolist()
    healthy_time_ = healthy_time.tolist()
    active_speed_, top_speed_ = active_speed.tolist(), top_speed.tolist()
    by_efficiency = [False] * n
    decide = evidence_pending
    for i in range(n):
        active = abs(expected[i]) > active_speed_[i]
        # (an idle ESC thruster's model only coasts: no measure of its efficiency)
        informative = active and transient[i] <= speed_noise and not suspect[i] and not (
            esc_[i] and not commanded_[i])
        x = expected[i] / top_speed_[i]
        weight = dt * x if informative else 0.0
        sxx_[i] = decay * sxx_[i] + weight * x
        sxy_[i] = decay * sxy_[i] + weight * (reading_[i] / top_speed_[i])
        known = sxx_[i] >= EFFICIENCY_MIN_INFORMATION
        if known:
            slope = sxy_[i] / sxx_[i]
            efficiency_[i] = slope * abs(slope)
            efficiency_known_[i] = True
        # behaving: commanded, reading as expected, efficiency back; idle time neither
        # counts nor breaks the run
        below = efficiency_[i] < recovered_efficiency
        if active and not mismatch[i] and not frozen[i] and not latched[i] and not below:
            healthy_time_[i] = healthy_time_[i] + dt
        elif mismatch[i] or below:
            healthy_time_[i] = 0.0
        by = known and not suspect[i] and (decision_[i] == OK or decision_[i] == DEGRADED)
        low = by and efficiency_[i] < degraded_efficiency
        # an efficiency verdict waits until the quicker signatures have had their chance
        low_time_[i] = low_time_[i] + dt if low else 0.0
        by_efficiency[i] = by and low_time_[i] >= efficiency_delay
        decide = decide or decision_[i] != OK or low
    as_bool = functools.partial(np.array, dtype=bool)
    return (expected, residual, band, suspect, as_bool(by_efficiency), as_bool(latched),
            np.array(speed_), np.array(efficiency_), as_bool(efficiency_known_),
            np.array(healthy_time_),
            evidence_pending, decide)


def estimates(reading, expected, suspect, decision, forward_coeff, reverse_coeff):
    """(expected thrust, thrust estimate, |reading|) as arrays; marks a sensor_fault thruster
    suspect (in the list ``suspect``), whose estimate is then its expected thrust
    (T = k w|w|). ``expected`` and the coefficients are lists."""
    expected_thrust = []
    thrust = []
    for i, (w, e, d, kf, kr) in enumerate(zip(reading.tolist(), expected, decision.tolist(),
                                              forward_coeff, reverse_coeff)):
        expected_thrust.append(_thrust_of_speed(e, kf, kr))
        if d == SENSOR_FAULT:
            suspect[i] = True
        thrust.append(expected_thrust[-1] if suspect[i] else _thrust_of_speed(w, kf, kr))
    return np.array(expected_thrust), np.array(thrust), np.abs(reading)
