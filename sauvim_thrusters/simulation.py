"""Amplifier, rotor and Hall-sensor simulation of every thruster (driver side).

Physics (paper Fig. 5-6; rotor model after Yoerger, Cooke and Slotine 1990):
    v      = clip(v_cmd, +-10 V)
    i      = clip(G (v + b), +-I_limit)                current-mode amplifier
    J dw/dt = K (i - i_f sgn w) - k_q w|w|             one-state rotor, static friction i_f
    T      = k_t w|w|                                  forward / reverse coefficients
At steady state T = (k_t K / k_q)(i -+ i_f): linear in voltage past a dead zone of
i_f / G volts, and linear in w|w| whatever the gain.

The Hall sensor counts motor-shaft edges (pulses per motor revolution x gear
ratio per propeller revolution) over a sliding window, so the measured speed
is quantised as on hardware. Integration uses a fixed step, independent of how
often the caller advances or reads it; the only randomness (the sensors'
initial phase) comes from the seed. numpy, with the integration loop on Python floats
(a thousand steps a second of numpy calls on 8-element arrays cost a driver 5 % of a core).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import VOLTAGE_LIMIT, PlantConfig

FAULT_KINDS = ('none', 'stuck', 'efficiency', 'hall_dead', 'hall_frozen', 'reversed',
               'current_limit')
FAULT_DESCRIPTIONS = {
    'none': 'healthy',
    'stuck': 'propeller stuck or motor dead: no speed and no thrust whatever the command',
    'efficiency': 'fouled or damaged propeller: load torque up by 1/value, so speed and '
                  'thrust drop (thrust to value x nominal at the same current)',
    'hall_dead': 'Hall sensor dead: measured speed reads 0 while the thruster runs',
    'hall_frozen': 'Hall sensor frozen: measured speed stuck at its last value',
    'reversed': 'reversed motor wiring: speed and thrust of the wrong sign',
    'current_limit': 'amplifier current limit dropped to value x nominal (battery sag)',
}


@dataclass(frozen=True)
class Fault:
    kind: str = 'none'
    value: float = 1.0  # fraction for 'efficiency' and 'current_limit'

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault '{self.kind}'; one of {', '.join(FAULT_KINDS)}")
        if self.kind in ('efficiency', 'current_limit') and not 0.0 < self.value <= 1.0:
            raise ValueError(f'{self.kind} fault needs a fraction in (0, 1], got {self.value}')


def _column(plants: tuple[PlantConfig, ...], attr: str) -> np.ndarray:
    return np.array([getattr(p, attr) for p in plants], dtype=float)


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


def _clamp_voltage(voltage):
    return np.array([0.0 if v != v else min(max(v, -VOLTAGE_LIMIT), VOLTAGE_LIMIT)
                     for v in voltage.tolist()])


def _integrate(count, steps, dt, window, gain, bias, current_limit, voltage_cmd, braking,
               sign, stuck, torque_constant, friction, kq_fwd, kq_rev, inertia,
               edges_per_rad, hall_dead, hall_frozen, speed, angle, current, edges_ring,
               measured):
    """``count`` fixed steps of every thruster (module doc), updating speed, angle, current,
    the Hall edge ring and the measured speed in place; returns the new step count.
    On Python floats: arrays in, ``tolist()``, the loop, written back."""
    if count <= 0:
        return steps
    window_steps = edges_ring.shape[0]
    (gain, bias, current_limit, voltage_cmd, braking, sign, stuck, torque_constant,
     friction, kq_fwd, kq_rev, inertia, edges_per_rad, hall_dead, hall_frozen) = (
        a.tolist() for a in (gain, bias, current_limit, voltage_cmd, braking, sign, stuck,
                             torque_constant, friction, kq_fwd, kq_rev, inertia,
                             edges_per_rad, hall_dead, hall_frozen))
    speed_, angle_, current_, measured_ = (speed.tolist(), angle.tolist(), current.tolist(),
                                           measured.tolist())
    ring = edges_ring.tolist()
    n = len(speed_)
    for _ in range(count):
        steps += 1
        row = ring[steps % window_steps]
        for j in range(n):
            i = min(max(gain[j] * (voltage_cmd[j] + bias[j]), -current_limit[j]),
                    current_limit[j])
            w = speed_[j]
            if braking[j]:
                # opposes the motion; at zero speed it is zero, so the rotor stays stopped
                i = -_sign(w * sign[j]) * current_limit[j]
            current_[j] = i
            drive = torque_constant[j] * i * sign[j]
            if w != 0.0:
                kq = kq_fwd[j] if w >= 0.0 else kq_rev[j]
                net = drive - friction[j] * _sign(w) - kq * w * abs(w)
                w_new = w + dt * net / inertia[j]
                # a moving rotor that would cross zero stops at zero
                if _sign(w_new) != _sign(w):
                    w_new = 0.0
            elif abs(drive) > friction[j]:  # a stopped one breaks away past static friction
                w_new = dt * (drive - friction[j] * _sign(drive)) / inertia[j]
            else:
                w_new = 0.0
            if stuck[j]:
                w_new = 0.0
            speed_[j] = w_new
            angle_[j] = angle_[j] + w_new * dt
            edges = math.floor(angle_[j] * edges_per_rad[j])
            counted = edges - row[j]
            row[j] = edges
            if hall_dead[j]:
                measured_[j] = 0.0
            elif not hall_frozen[j]:
                measured_[j] = counted / (edges_per_rad[j] * window)
    speed[:], angle[:], current[:], measured[:] = speed_, angle_, current_, measured_
    edges_ring[:] = ring
    return steps


class ThrusterSimulation:
    """All thrusters of a vehicle, integrated together at a fixed step."""

    def __init__(self, plants: tuple[PlantConfig, ...], step: float = 1e-3,
                 speed_window: float = 0.05, seed: int = 0):
        self.plants = tuple(plants)
        self.dt = float(step)
        n = len(self.plants)
        self.gain = _column(plants, 'amplifier_gain')
        self.bias = _column(plants, 'offset_bias')
        self.nominal_current_limit = _column(plants, 'current_limit')
        self.friction = _column(plants, 'friction_current') * _column(plants, 'torque_constant')
        self.torque_constant = _column(plants, 'torque_constant')
        self.nominal_kq_fwd = _column(plants, 'forward_torque_coeff')
        self.nominal_kq_rev = _column(plants, 'reverse_torque_coeff')
        self.kt_fwd = _column(plants, 'forward_thrust_coeff')
        self.kt_rev = _column(plants, 'reverse_thrust_coeff')
        self.inertia = _column(plants, 'rotor_inertia')
        self.edges_per_rad = (_column(plants, 'hall_pulses_per_rev')
                              * _column(plants, 'gear_ratio') / (2.0 * np.pi))
        self.window_steps = max(1, int(round(speed_window / self.dt)))
        self.window = self.window_steps * self.dt
        rng = np.random.default_rng(seed)
        self.angle = rng.uniform(0.0, 2.0 * np.pi, n)  # Hall sensor phase
        self.speed = np.zeros(n)
        self.current = np.zeros(n)
        self.voltage_cmd = np.zeros(n)
        self.time = 0.0
        self.steps = 0
        self._edges = np.zeros((self.window_steps, n), dtype=np.int64)
        self._edges[:] = np.floor(self.angle * self.edges_per_rad)
        self._measured = np.zeros(n)
        self.faults = [Fault()] * n
        self._apply_faults()
        self.braking = np.zeros(n, dtype=bool)
        self.set_voltage(self.voltage_cmd)

    @property
    def n(self) -> int:
        return len(self.plants)

    def set_fault(self, index: int, fault: Fault) -> None:
        self.faults[index] = fault
        self._apply_faults()

    def _apply_faults(self) -> None:
        kinds = [f.kind for f in self.faults]
        values = np.array([f.value for f in self.faults])
        self._stuck = np.array([k == 'stuck' for k in kinds])
        self._sign = np.where([k == 'reversed' for k in kinds], -1.0, 1.0)
        self._hall_dead = np.array([k == 'hall_dead' for k in kinds])
        self._hall_frozen = np.array([k == 'hall_frozen' for k in kinds])
        efficiency = np.where([k == 'efficiency' for k in kinds], values, 1.0)
        self.kq_fwd = self.nominal_kq_fwd / efficiency
        self.kq_rev = self.nominal_kq_rev / efficiency
        self.current_limit = self.nominal_current_limit * np.where(
            [k == 'current_limit' for k in kinds], values, 1.0)
        self.speed[self._stuck] = 0.0

    def set_brake(self, on: bool) -> None:
        """Brake every rotor to a stop at the current limit (an amplifier's brake mode,
        as ESCs do on a safe stop) instead of letting it coast; off on the next command."""
        self.braking[:] = on

    def set_voltage(self, voltage: np.ndarray) -> None:
        """The amplifier inputs, clamped to +-10 V (NaN reads as 0 V)."""
        voltage = np.asarray(voltage, dtype=float)
        if voltage.shape != (self.n,):  # another shape would broadcast
            raise ValueError(f'expected {self.n} voltages, got shape {voltage.shape}')
        self.voltage_cmd = _clamp_voltage(voltage)

    def step(self, count: int = 1) -> None:
        """Advance ``count`` fixed steps."""
        self.steps = _integrate(
            count, self.steps, self.dt, self.window, self.gain, self.bias,
            self.current_limit, self.voltage_cmd, self.braking, self._sign, self._stuck,
            self.torque_constant, self.friction, self.kq_fwd, self.kq_rev, self.inertia,
            self.edges_per_rad, self._hall_dead, self._hall_frozen,
            self.speed, self.angle, self.current, self._edges, self._measured)
        self.time = self.steps * self.dt

    def advance_to(self, t: float, max_steps: int = 100000) -> int:
        """Step until the simulation time reaches ``t`` (whole steps); returns steps taken."""
        count = int((t - self.time) / self.dt + 1e-9)
        count = max(0, min(count, max_steps))
        self.step(count)
        return count

    @property
    def measured_speed(self) -> np.ndarray:
        """Shaft speed as the Hall sensor counts it over the window (rad/s)."""
        return self._measured.copy()

    @property
    def thrust(self) -> np.ndarray:
        """True thrust (N): the ground truth, for tests and plots."""
        w = self.speed
        return np.where(w >= 0.0, self.kt_fwd, self.kt_rev) * w * np.abs(w)

    def steady_state_speed(self, voltage: np.ndarray) -> np.ndarray:
        """Analytic healthy steady-state speed for a constant voltage (for checks)."""
        v = np.clip(np.asarray(voltage, dtype=float), -VOLTAGE_LIMIT, VOLTAGE_LIMIT)
        i = np.clip(self.gain * (v + self.bias), -self.nominal_current_limit,
                    self.nominal_current_limit)
        drive = self.torque_constant * i
        net = np.maximum(np.abs(drive) - self.friction, 0.0)
        kq = np.where(drive >= 0.0, self.nominal_kq_fwd, self.nominal_kq_rev)
        return np.sign(drive) * np.sqrt(net / kq)
