"""Simulation of every thruster of a vehicle (driver side): amplifier or ESC plants.

Paper plant, ``sim.kind: amplifier`` (paper Fig. 5-6; rotor model after Yoerger, Cooke and
Slotine 1990):
    v      = clip(v_cmd, +-10 V)
    i      = clip(G (v + b), +-I_limit)                current-mode amplifier
    J dw/dt = K (i - i_f sgn w) - k_q w|w|             one-state rotor, static friction i_f
    T      = k_t w|w|                                  forward / reverse coefficients
At steady state T = (k_t K / k_q)(i -+ i_f): linear in voltage past a dead zone of
i_f / G volts, and linear in w|w| whatever the gain. The Hall sensor counts motor-shaft
edges (pulses per motor revolution x gear ratio per propeller revolution) over a sliding
window, so the measured speed is quantised as on hardware.

ESC plant, ``sim.kind: esc`` (esc_plant.py): open-loop ESC on the battery (battery.py), DC
brushless motor, propeller, eRPM telemetry. The battery's terminal voltage of one step
supplies every ESC in the next; their supply currents drain it.

Integration uses a fixed step, independent of how often the caller advances or reads it;
the only randomness (the sensors' initial phase) comes from the seed. Plain numpy, each step
vectorised over the thrusters (no compiled kernel: it would cost every process 0.5 s of
import and ~140 MB; benchmarks/bench_simulation.py prints the per-step cost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .battery import Battery
from ..vehicle.param_schema import FAULT_KINDS, VOLTAGE_LIMIT
from ..vehicle.thruster_config import EscPlantConfig, PlantConfig
from .esc_plant import RPM_PER_RAD_S, EscPlants

FAULT_DESCRIPTIONS = {
    'none': 'healthy',
    'stuck': 'propeller stuck or motor dead: no speed and no thrust whatever the command',
    'efficiency': 'fouled or damaged propeller: load torque up by 1/value, so speed and '
                  'thrust drop (thrust to value x nominal at the same current)',
    'hall_dead': 'Hall sensor (ESC: eRPM telemetry) dead: measured speed reads 0 while the '
                 'thruster runs',
    'hall_frozen': 'Hall sensor (ESC: eRPM telemetry) frozen: measured speed stuck at its '
                   'last value',
    'reversed': 'reversed motor wiring: speed and thrust of the wrong sign',
    'current_limit': 'amplifier current limit dropped to value x nominal (battery sag); '
                     'ESC: its supply drops to value x the battery voltage (a bad connector)',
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


def _column(plants, attr: str) -> np.ndarray:
    return np.array([getattr(p, attr) for p in plants], dtype=float)


class ThrusterSimulation:
    """All thrusters of a vehicle, integrated together at a fixed step.

    ESC plants need a supply: ``battery`` (shared by them all), or ``supply_voltage`` (V,
    scalar or one per thruster: a fixed bench supply, as virtual_rig uses).

    The amplifier plants step in a plain Python loop over the thrusters (for the 8 of a
    vehicle it costs a fifth of the numpy expressions of the same arithmetic), the ESC
    plants as numpy arrays (esc_plant.py; the same code gives the steady state)."""

    def __init__(self, plants: tuple[PlantConfig | EscPlantConfig, ...], step: float = 1e-3,
                 speed_window: float = 0.05, seed: int = 0, battery: Battery | None = None,
                 supply_voltage: float | np.ndarray | None = None):
        self.plants = tuple(plants)
        self.dt = float(step)
        n = len(self.plants)
        is_esc = np.array([getattr(p, 'kind', 'amplifier') == 'esc' for p in self.plants],
                          dtype=bool)
        self._esc_index = np.flatnonzero(is_esc)
        self._amp_index = np.flatnonzero(~is_esc)
        self._amp_list = self._amp_index.tolist()
        amp = [self.plants[j] for j in self._amp_index]
        self.gain = [p.amplifier_gain for p in amp]
        self.bias = [p.offset_bias for p in amp]
        self.nominal_current_limit = [p.current_limit for p in amp]
        self.friction = [p.friction_current * p.torque_constant for p in amp]
        self.torque_constant = [p.torque_constant for p in amp]
        self.nominal_kq_fwd = [p.forward_torque_coeff for p in amp]
        self.nominal_kq_rev = [p.reverse_torque_coeff for p in amp]
        self.kt_fwd = np.array([p.forward_thrust_coeff for p in amp])
        self.kt_rev = np.array([p.reverse_thrust_coeff for p in amp])
        self.inertia = [p.rotor_inertia for p in amp]
        self.edges_per_rad = [p.hall_pulses_per_rev * p.gear_ratio / (2.0 * np.pi) for p in amp]
        self.esc = EscPlants(tuple(self.plants[j] for j in self._esc_index))
        if self.esc.n and battery is None and supply_voltage is None:
            raise ValueError('ESC plants need a battery or a supply_voltage')
        self.battery = battery
        self._fixed_supply = (None if supply_voltage is None else np.broadcast_to(
            np.asarray(supply_voltage, dtype=float), (n,))[self._esc_index].copy())
        self.window_steps = max(1, int(round(speed_window / self.dt)))
        self.window = self.window_steps * self.dt
        self._telemetry_steps = np.maximum(
            1, np.round(1.0 / (self.esc.telemetry_rate * self.dt))).astype(np.int64)
        rng = np.random.default_rng(seed)
        angle = rng.uniform(0.0, 2.0 * np.pi, n)  # Hall sensor and telemetry phase
        # amplifier state: Python lists (the loop's own); ESC state: numpy arrays
        self._w = [0.0] * len(amp)
        self._angle = angle[self._amp_index].tolist()
        self._current = [0.0] * len(amp)
        self._measured = [0.0] * len(amp)
        self._edges = [[int(np.floor(a * e)) for a, e in zip(self._angle, self.edges_per_rad)]
                       for _ in range(self.window_steps)]
        self._esc_w = [0.0] * self.esc.n
        self._esc_angle = angle[self._esc_index].tolist()
        self._esc_current = [0.0] * self.esc.n
        self._esc_measured = [0.0] * self.esc.n
        self._telemetry_angle = list(self._esc_angle)
        esc = self.esc
        self._esc_params = list(zip(
            esc.ke.tolist(), esc.resistance.tolist(), esc.idle_current.tolist(),
            esc.q2_fwd.tolist(), esc.q3_fwd.tolist(), esc.q2_rev.tolist(), esc.q3_rev.tolist(),
            esc.inertia.tolist(), [p.duty_supplies for p in esc.plants],
            self._telemetry_steps.tolist(),
            (esc.erpm_resolution / (esc.pole_pairs * RPM_PER_RAD_S)).tolist()))
        self._esc_fixed = (None if self._fixed_supply is None else self._fixed_supply.tolist())
        self.time = 0.0
        self.steps = 0
        self.faults = [Fault()] * n
        self.braking = np.zeros(n, dtype=bool)
        self._amp_braking = [False] * len(amp)
        self._esc_braking = False
        self.set_voltage(np.zeros(n))
        self._apply_faults()

    @property
    def n(self) -> int:
        return len(self.plants)

    def _merge(self, amp, esc) -> np.ndarray:
        out = np.empty(self.n)
        out[self._amp_index] = amp
        out[self._esc_index] = esc
        return out

    @property
    def speed(self) -> np.ndarray:
        """True shaft speed (rad/s)."""
        return self._merge(self._w, self._esc_w)

    @property
    def angle(self) -> np.ndarray:
        """Shaft angle (rad)."""
        return self._merge(self._angle, self._esc_angle)

    @property
    def current(self) -> np.ndarray:
        """Amplifier (motor) current; for an ESC thruster, the supply current it draws (A)."""
        return self._merge(self._current, self._esc_current)

    @property
    def measured_speed(self) -> np.ndarray:
        """Shaft speed as the Hall sensor counts it over the window, or as the ESC telemetry
        reports it (rad/s)."""
        return self._merge(self._measured, self._esc_measured)

    @property
    def supply_current(self) -> float:
        """Total current the ESC thrusters draw from the supply (A)."""
        return float(sum(self._esc_current))

    def set_fault(self, index: int, fault: Fault) -> None:
        self.faults[index] = fault
        self._apply_faults()

    def _apply_faults(self) -> None:
        kinds = np.array([f.kind for f in self.faults])
        values = np.array([f.value for f in self.faults])
        efficiency = np.where(kinds == 'efficiency', values, 1.0)
        limit = np.where(kinds == 'current_limit', values, 1.0)
        sign = np.where(kinds == 'reversed', -1.0, 1.0)
        a, e = self._amp_index, self._esc_index
        self._stuck = [bool(k == 'stuck') for k in kinds[a]]
        self._sign = sign[a].tolist()
        self._hall_dead = [bool(k == 'hall_dead') for k in kinds[a]]
        self._hall_frozen = [bool(k == 'hall_frozen') for k in kinds[a]]
        self.kq_fwd = [q / f for q, f in zip(self.nominal_kq_fwd, efficiency[a].tolist())]
        self.kq_rev = [q / f for q, f in zip(self.nominal_kq_rev, efficiency[a].tolist())]
        self.current_limit = [c * f for c, f in zip(self.nominal_current_limit,
                                                    limit[a].tolist())]
        for j, stuck in enumerate(self._stuck):
            if stuck:
                self._w[j] = 0.0
        self._esc_faults = list(zip(
            [bool(k == 'stuck') for k in kinds[e]], sign[e].tolist(),
            [bool(k == 'hall_dead') for k in kinds[e]],
            [bool(k == 'hall_frozen') for k in kinds[e]], (1.0 / efficiency[e]).tolist(),
            limit[e].tolist()))
        for j, fault in enumerate(self._esc_faults):
            if fault[0]:
                self._esc_w[j] = 0.0

    def set_brake(self, on: bool) -> None:
        """Brake every rotor to a stop (amplifiers at their current limit, ESCs with shorted
        windings, as ESCs do on a safe stop) instead of letting it coast; off on the next
        command."""
        self.braking[:] = on
        self._amp_braking = [bool(on)] * len(self._amp_index)
        self._esc_braking = bool(on)

    def set_voltage(self, voltage: np.ndarray) -> None:
        """The amplifier and ESC inputs, clamped to +-10 V (NaN reads as 0 V)."""
        voltage = np.asarray(voltage, dtype=float)
        if voltage.shape != (self.n,):
            raise ValueError(f'expected {self.n} voltages, got shape {voltage.shape}')
        # on Python floats, eight of them: fewer numpy calls than the clamp's arithmetic
        clamped = [0.0 if v != v else VOLTAGE_LIMIT if v > VOLTAGE_LIMIT else
                   -VOLTAGE_LIMIT if v < -VOLTAGE_LIMIT else v for v in voltage.tolist()]
        self.voltage_cmd = np.array(clamped)
        self._amp_voltage = [clamped[j] for j in self._amp_list]
        if not self.esc.n:
            return
        u = self.voltage_cmd[self._esc_index]
        self._esc_u = u.tolist()
        self._esc_rows = [None] * self.esc.n  # per thruster: its duty in each table row
        for (idx, *_), rows in zip(self.esc._groups, self.esc.row_duties(u)):
            for c, j in enumerate(idx.tolist()):
                self._esc_rows[j] = rows[:, c].tolist()

    @property
    def supply_voltage(self) -> np.ndarray:
        """Supply voltage at each ESC thruster now (V; empty without ESC thrusters)."""
        if self._fixed_supply is not None:
            return self._fixed_supply
        return np.full(self.esc.n, self.battery.voltage())

    def step(self, count: int = 1) -> None:
        """Advance ``count`` fixed steps (none if ``count`` <= 0)."""
        if count <= 0:
            return
        first = self.steps
        if self._amp_list:
            self._step_amplifiers(first, count)
        if self.esc.n:  # the battery couples them: step by step
            for _ in range(count):
                self.steps += 1
                self._step_escs()
        self.steps = first + count
        self.time = self.steps * self.dt

    def _step_amplifiers(self, first: int, count: int) -> None:
        """Steps ``first + 1 .. first + count`` of the amplifier plants (module doc).

        Thruster by thruster, all the steps of one before the next: they do not interact,
        and the constants of one thruster are read once instead of at every step (1.8-2.9 x
        less time for the driver's ten steps a tick). Each thruster's arithmetic is,
        operation for operation, that of the numba kernel it replaced: the results are
        bitwise the same.
        """
        dt, window, rows = self.dt, self.window, self._edges
        ring_steps = self.window_steps
        w_all, angle, current, measured = self._w, self._angle, self._current, self._measured
        for j in range(len(w_all)):
            limit = self.current_limit[j]
            sign = self._sign[j]
            driven = min(max(self.gain[j] * (self._amp_voltage[j] + self.bias[j]), -limit),
                         limit)
            braking = self._amp_braking[j]
            torque_constant, friction = self.torque_constant[j], self.friction[j]
            kq_fwd, kq_rev, inertia = self.kq_fwd[j], self.kq_rev[j], self.inertia[j]
            stuck, hall_dead = self._stuck[j], self._hall_dead[j]
            hall_frozen, edges_per_rad = self._hall_frozen[j], self.edges_per_rad[j]
            w, a, i, speed = w_all[j], angle[j], current[j], measured[j]
            for k in range(first + 1, first + count + 1):
                i = driven
                if braking:
                    # opposes the motion; at zero speed it is zero, so the rotor stays stopped
                    i = -_sign(w * sign) * limit
                drive = torque_constant * i * sign
                if w != 0.0:
                    kq = kq_fwd if w >= 0.0 else kq_rev
                    net = drive - friction * _sign(w) - kq * w * abs(w)
                    w_new = w + dt * net / inertia
                    if _sign(w_new) != _sign(w):  # a moving rotor that would cross zero stops
                        w_new = 0.0
                elif abs(drive) > friction:  # a stopped one breaks away past static friction
                    w_new = dt * (drive - friction * _sign(drive)) / inertia
                else:
                    w_new = 0.0
                if stuck:
                    w_new = 0.0
                w = w_new
                a = a + w_new * dt
                ring = rows[k % ring_steps]
                edges = math.floor(a * edges_per_rad)
                counted = edges - ring[j]
                ring[j] = edges
                if hall_dead:
                    speed = 0.0
                elif not hall_frozen:
                    speed = counted / (edges_per_rad * window)
            w_all[j], angle[j], current[j], measured[j] = w, a, i, speed

    def _step_escs(self) -> None:
        """One step of the ESC plants (esc_plant.py, the same physics as its steady state) and
        the battery, in a plain Python loop as the amplifiers'."""
        dt = self.dt
        supply = None if self._esc_fixed is not None else self.battery.voltage()
        braking = self._esc_braking
        total = 0.0
        w_all, angle, drawn_all = self._esc_w, self._esc_angle, self._esc_current
        for j, (ke, r, idle, q2f, q3f, q2r, q3r, inertia, supplies, telemetry_steps,
                quantum) in enumerate(self._esc_params):
            stuck, sign, hall_dead, hall_frozen, load_scale, fraction = self._esc_faults[j]
            v = supply if supply is not None else self._esc_fixed[j]
            duty = _blend(self._esc_rows[j], supplies, v)
            u = self._esc_u[j]
            # 'reversed': phase wires swapped; 'current_limit': the ESC sees value x the
            # supply (a bad connector)
            vm = 0.0 if braking else _sign(u) * duty * v * fraction * sign
            # a stalled motor trips the ESC's stall protection: it stops driving
            driving = (braking or duty > 0.0) and not stuck
            g = 1.0 / r if driving else 0.0
            w = w_all[j]
            a = abs(w)
            q2, q3 = (q2f, q3f) if w >= 0.0 else (q2r, q3r)
            # 'efficiency': a fouled propeller, load torque up by 1/value
            load = _sign(w) * (q2 * a * a + q3 * a * a * a) * load_scale
            slope = (2.0 * q2 * a + 3.0 * q3 * a * a) * load_scale
            # linearly implicit Euler: stable for this stiff (electrically damped) rotor at
            # any step, and exact at steady state
            rate = (ke * (vm - ke * w) * g - load) / inertia
            rate_slope = -(ke * ke * g + slope) / inertia
            w_new = 0.0 if stuck else w + dt * rate / (1.0 - dt * rate_slope)
            w_all[j] = w_new
            motor_current = (vm - ke * w_new) * g
            # power balance of the ESC, plus its own draw
            drawn = duty * _sign(vm) * motor_current + idle if driving and duty > 0.0 else 0.0
            drawn_all[j] = drawn
            total += drawn
            angle[j] += w_new * dt
            # telemetry: mean speed over each period (commutation timing), eRPM quantised
            if hall_dead:
                self._esc_measured[j] = 0.0
            elif self.steps % telemetry_steps == 0:
                mean = (angle[j] - self._telemetry_angle[j]) / (telemetry_steps * dt)
                self._telemetry_angle[j] = angle[j]
                if not hall_frozen:
                    self._esc_measured[j] = round(mean / quantum) * quantum
        if supply is not None:
            self.battery.draw(total, dt)

    def advance_to(self, t: float, max_steps: int = 100000) -> int:
        """Step until the simulation time reaches ``t`` (whole steps); returns steps taken."""
        count = int((t - self.time) / self.dt + 1e-9)
        count = max(0, min(count, max_steps))
        self.step(count)
        return count

    @property
    def thrust(self) -> np.ndarray:
        """True thrust (N): the ground truth, for tests and plots."""
        w = np.array(self._w)
        return self._merge(np.where(w >= 0.0, self.kt_fwd, self.kt_rev) * w * np.abs(w),
                           self.esc.thrust(np.array(self._esc_w)))

    def steady_state_speed(self, voltage: np.ndarray) -> np.ndarray:
        """Analytic healthy steady-state speed of the amplifier plants for constant voltages
        (for checks; ESC plants: ``esc.steady_state``)."""
        if self._esc_index.size:
            raise ValueError('steady_state_speed is for amplifier plants; use esc.steady_state')
        gain, bias, limit = (np.array(x) for x in
                             (self.gain, self.bias, self.nominal_current_limit))
        v = np.clip(np.asarray(voltage, dtype=float), -VOLTAGE_LIMIT, VOLTAGE_LIMIT)
        i = np.clip(gain * (v + bias), -limit, limit)
        drive = np.array(self.torque_constant) * i
        net = np.maximum(np.abs(drive) - np.array(self.friction), 0.0)
        kq = np.where(drive >= 0.0, self.nominal_kq_fwd, self.nominal_kq_rev)
        return np.sign(drive) * np.sqrt(net / kq)


def _blend(row_duty: list[float], supplies: tuple[float, ...], supply: float) -> float:
    """esc_plant.EscPlants.blend for one thruster."""
    last = len(supplies) - 1
    if last == 0:
        return row_duty[0]
    k = 0
    while k < last - 1 and supplies[k + 1] < supply:
        k += 1
    frac = min(max((supply - supplies[k]) / (supplies[k + 1] - supplies[k]), 0.0), 1.0)
    return row_duty[k] * (1.0 - frac) + row_duty[k + 1] * frac


def _sign(x: float) -> float:
    """np.sign for one float (NaN stays NaN)."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else x * 0.0
