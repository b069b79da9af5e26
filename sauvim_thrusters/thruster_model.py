"""Allocator- and estimator-side thruster models (paper Fig. 5 and Fig. 6).

Thrust to voltage is the paper's pair of linear equations per thruster:
    v = v_dz_fwd + T / s_fwd   for T > 0
    v = -v_dz_rev + T / s_rev  for T < 0
    v = 0                      for T = 0
plus the thruster's voltage offset, clamped to the amplifier's +/-10 V. A thrust below
ZERO_THRUST is zero: solver round-off (1e-15 N) on an unused thruster must give 0 V, not
the edge of its dead zone, where the model jumps.
Thrust from shaft speed: T = k_fwd w|w| (w >= 0), k_rev w|w| (w < 0).
All functions are vectorised over the thrusters. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import VOLTAGE_LIMIT, SystemConfig

ZERO_THRUST = 1e-9  # N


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
        return ThrusterModels(**{f: cfg.column(f) for f in ThrusterModels.__dataclass_fields__})

    def thrust_to_voltage(self, thrust: np.ndarray) -> np.ndarray:
        thrust = np.asarray(thrust, dtype=float)
        v = np.where(thrust > ZERO_THRUST, self.forward_deadzone + thrust / self.forward_slope,
                     np.where(thrust < -ZERO_THRUST,
                              -self.reverse_deadzone + thrust / self.reverse_slope, 0.0))
        return np.clip(v + self.voltage_offset, -VOLTAGE_LIMIT, VOLTAGE_LIMIT)

    def voltage_to_thrust(self, voltage: np.ndarray) -> np.ndarray:
        """Inverse of thrust_to_voltage; 0 inside the dead zone."""
        v = np.asarray(voltage, dtype=float) - self.voltage_offset
        fwd = np.maximum(v - self.forward_deadzone, 0.0) * self.forward_slope
        rev = np.minimum(v + self.reverse_deadzone, 0.0) * self.reverse_slope
        return fwd + rev

    def thrust_from_speed(self, speed: np.ndarray) -> np.ndarray:
        speed = np.asarray(speed, dtype=float)
        k = np.where(speed >= 0.0, self.forward_thrust_coeff, self.reverse_thrust_coeff)
        return k * speed * np.abs(speed)

    def speed_from_thrust(self, thrust: np.ndarray) -> np.ndarray:
        thrust = np.asarray(thrust, dtype=float)
        k = np.where(thrust >= 0.0, self.forward_thrust_coeff, self.reverse_thrust_coeff)
        return np.sign(thrust) * np.sqrt(np.abs(thrust) / k)
