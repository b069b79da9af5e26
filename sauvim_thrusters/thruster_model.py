"""Allocator- and estimator-side thruster models (paper Fig. 5 and Fig. 6).

Thrust to voltage is the paper's pair of linear equations per thruster:
    v = v_dz_fwd + T / s_fwd   for T > 0
    v = -v_dz_rev + T / s_rev  for T < 0
    v = 0                      for T = 0
plus the thruster's voltage offset, clamped to the amplifier's +/-10 V. A thrust below
ZERO_THRUST is zero: solver round-off (1e-15 N) on an unused thruster must give 0 V, not
the edge of its dead zone, where the model jumps.
Thrust from shaft speed: T = k_fwd w|w| (w >= 0), k_rev w|w| (w < 0).
All functions are vectorised over the thrusters. numpy; the two that run on every
command or reading are compiled by numba (one call instead of ten numpy calls, each of
which costs a node tens of microseconds on a cold wake-up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .config import VOLTAGE_LIMIT, SystemConfig

ZERO_THRUST = 1e-9  # N


@njit(cache=True, error_model='numpy')
def _thrust_to_voltage(thrust, forward_deadzone, forward_slope, reverse_deadzone,
                       reverse_slope, offset):
    v = np.empty(thrust.size)
    for i in range(thrust.size):
        t = thrust[i]
        if t > ZERO_THRUST:
            x = forward_deadzone[i] + t / forward_slope[i]
        elif t < -ZERO_THRUST:
            x = -reverse_deadzone[i] + t / reverse_slope[i]
        else:  # also NaN
            x = 0.0
        v[i] = min(max(x + offset[i], -VOLTAGE_LIMIT), VOLTAGE_LIMIT)
    return v


@njit(cache=True, error_model='numpy')
def thrust_of_speed(w, forward_coeff, reverse_coeff):
    """T = k w|w| of one thruster (Fig. 6), for the compiled callers."""
    return (forward_coeff if w >= 0.0 else reverse_coeff) * w * abs(w)


@njit(cache=True, error_model='numpy')
def _thrust_from_speed(speed, forward_coeff, reverse_coeff):
    thrust = np.empty(speed.size)
    for i in range(speed.size):
        thrust[i] = thrust_of_speed(speed[i], forward_coeff[i], reverse_coeff[i])
    return thrust


@dataclass(frozen=True)
class ThrusterModels:
    """Per-thruster model coefficients as arrays, in thruster order."""

    forward_slope: np.ndarray
    reverse_slope: np.ndarray
    forward_deadzone: np.ndarray
    reverse_deadzone: np.ndarray
    voltage_offset: np.ndarray
    forward_thrust_coeff: np.ndarray
    reverse_thrust_coeff: np.ndarray
    max_forward_thrust: np.ndarray
    max_reverse_thrust: np.ndarray

    @staticmethod
    def from_config(cfg: SystemConfig) -> 'ThrusterModels':
        models = ThrusterModels(**{f: cfg.column(f)
                                   for f in ThrusterModels.__dataclass_fields__})
        zeros = np.zeros(len(cfg.thrusters))  # compile (or load from the cache) now
        models.thrust_to_voltage(zeros)
        models.thrust_from_speed(zeros)
        return models

    def _per_thruster(self, values) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.shape != self.forward_slope.shape:  # the kernels index without checks
            raise ValueError(f'expected {self.forward_slope.size} values, one per thruster, '
                             f'got shape {values.shape}')
        return values

    def thrust_to_voltage(self, thrust: np.ndarray) -> np.ndarray:
        return _thrust_to_voltage(self._per_thruster(thrust), self.forward_deadzone,
                                  self.forward_slope, self.reverse_deadzone,
                                  self.reverse_slope, self.voltage_offset)

    def voltage_to_thrust(self, voltage: np.ndarray) -> np.ndarray:
        """Inverse of thrust_to_voltage; 0 inside the dead zone."""
        v = np.asarray(voltage, dtype=float) - self.voltage_offset
        fwd = np.maximum(v - self.forward_deadzone, 0.0) * self.forward_slope
        rev = np.minimum(v + self.reverse_deadzone, 0.0) * self.reverse_slope
        return fwd + rev

    def thrust_from_speed(self, speed: np.ndarray) -> np.ndarray:
        return _thrust_from_speed(self._per_thruster(speed), self.forward_thrust_coeff,
                                  self.reverse_thrust_coeff)

    def speed_from_thrust(self, thrust: np.ndarray) -> np.ndarray:
        thrust = np.asarray(thrust, dtype=float)
        k = np.where(thrust >= 0.0, self.forward_thrust_coeff, self.reverse_thrust_coeff)
        return np.sign(thrust) * np.sqrt(np.abs(thrust) / k)
