"""Simulated vehicle battery that supplies the ESC thrusters (thruster_driver_node).

    V   = OCV(q) - R_int I          terminal voltage sags with the total current I
    dq/dt = I                       q: charge used (Ah), from (1 - initial_charge) x capacity
OCV(q) is the ``battery.ocv_curve`` (open-circuit voltage at equally spaced charge used,
full to empty), linear in between and held at its last value past empty. With
``battery.fixed_voltage`` > 0 it is a fixed supply instead (bench supply, tether): no sag,
no drain. Regenerated current (I < 0) charges it back, up to full. The terminal voltage
never goes below 0 V. Pure Python.
"""

from __future__ import annotations

import math

from ..vehicle.config import BatteryConfig


class Battery:
    def __init__(self, cfg: BatteryConfig):
        self.cfg = cfg
        self.capacity = cfg.capacity
        self.charge_used = (1.0 - cfg.initial_charge) * cfg.capacity  # Ah
        self.current = 0.0  # A, drawn by the thrusters (negative: charging)
        self._curve = tuple(cfg.ocv_curve)

    @property
    def fixed(self) -> bool:
        return self.cfg.fixed_voltage > 0.0

    @property
    def charge(self) -> float:
        """Charge left (Ah)."""
        return max(self.capacity - self.charge_used, 0.0)

    @property
    def state_of_charge(self) -> float:
        """Charge left as a fraction of capacity (0..1)."""
        return min(max(self.charge / self.capacity, 0.0), 1.0)

    def open_circuit_voltage(self) -> float:
        if self.fixed:
            return self.cfg.fixed_voltage
        used = min(max(self.charge_used / self.capacity, 0.0), 1.0) * (len(self._curve) - 1)
        k = min(int(math.floor(used)), len(self._curve) - 2)
        frac = used - k
        return self._curve[k] * (1.0 - frac) + self._curve[k + 1] * frac

    def voltage(self, current: float | None = None) -> float:
        """Terminal voltage (V) while delivering ``current`` (default: the last one)."""
        if self.fixed:
            return self.cfg.fixed_voltage
        i = self.current if current is None else current
        return max(self.open_circuit_voltage() - self.cfg.internal_resistance * i, 0.0)

    def draw(self, current: float, dt: float) -> None:
        """Deliver ``current`` (A) for ``dt`` seconds."""
        if not math.isfinite(current):
            return  # a broken reading never drains the model
        self.current = current
        if not self.fixed:
            self.charge_used = max(self.charge_used + current * dt / 3600.0, 0.0)
