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
command or reading loop over Python floats (one pass instead of ten numpy calls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import VOLTAGE_LIMIT, SystemConfig

ZERO_THRUST = 1e-9  # N


def _thrust_to_voltage(thrust, forward_deadzone, forward_slope, reverse_deadzone,
                       reverse_slope, offset):
    v = []
    for t, dzf, sf, dzr, sr, off in zip(thrust.tolist(), forward_deadzone.tolist(),
                                        forward_slope.tolist(), reverse_deadzone.tolist(),
                                        reverse_slope.tolist(), offset.tolist()):
        if t > ZERO_THRUST:
            x = dzf + t / sf
        elif t < -ZERO_THRUST:
            x = -dzr + t / sr
        else:  # also NaN
            x = 0.0
        v.append(min(max(x + off, -VOLTAGE_LIMIT), VOLTAGE_LIMIT))
    return np.array(v)


def thrust_of_speed(w, forward_coeff, reverse_coeff):
    """T = k w|w| of one thruster (Fig. 6)."""
    return (forward_coeff if w >= 0.0 else reverse_coeff) * w * abs(w)


def _thrust_from_speed(speed, forward_coeff, reverse_coeff):
    return np.array([thrust_of_speed(w, kf, kr) for w, kf, kr in zip(
        speed.tolist(), forward_coeff.tolist(), reverse_coeff.tolist())])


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
        return models

    def _per_thruster(self, values) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.shape != self.forward_slope.shape:  # zip would truncate silently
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
