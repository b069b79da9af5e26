"""Fault detection and isolation of every thruster from its redundant signals.

What was commanded (the amplifier voltage) and what the Hall sensor says (the
shaft speed) are two views of the same rotor. The detector runs the rotor's own
dynamics on the command, in the estimator's model units,

    dw/dt = b (v - v_off - v_dz sgn w) - a w|w|       (static friction at w = 0)

with b = a forward_slope / forward_thrust_coeff and a = 1 / (2 tau w_max) from
the thruster's ``time_constant`` tau about max forward thrust (speed w_max): at
steady state this is exactly the calibrated T = slope (v - v_dz) = k w|w|.

An ESC thruster (``model: esc``) is an open-loop ESC on a battery: its steady speed is the
ESC model's at the input and at the present supply (``set_supply``: the battery_state voltage,
re-derived for a change of SUPPLY_RESOLUTION or more; the nominal ``supply_voltage`` without
one), the very model the allocator inverts, and its rotor is damped by the motor's back-EMF
as well as by the propeller (``response_model``), so a sagging battery is not a fault and a
spin-up is still expected. Inside the lines' dead zone (derived from its curve) the ESC may
drive or not: the model coasts and the reading is no evidence. Its speed is the ESC's
telemetry, a quantised mean that can stay exactly put while the rotor is steady: such a
reading is frozen only once the command has moved FROZEN_COMMAND_STEP since. A dead
telemetry reads 0 at once, as a stuck rotor does, and is taken as FAILED (the safe verdict).

A command takes effect when it arrives; with no fresh command for
command_timeout the voltage ramps to 0 as the driver's watchdog does. The
expected speed is averaged over the Hall counting window like the real reading,
so the spin-up after a command step is expected, not a fault. A reading
disagrees when it is further from the expected one than

    band = speed_noise + speed_tolerance |w_expected| + timing_tolerance |dw_expected/dt|

(the last term: a command that reached the amplifier a little earlier or later
shifts a transient in time). What a disagreeing reading looks like names the fault:

- exactly 0 (no Hall edges) while the command asks for speed: the rotor does not
  turn (FAILED) -- unless the reading fell to 0 faster than any rotor can, which
  only a dead sensor does (SENSOR_FAULT): after a stop the window average decays
  over one window, so within dt it can fall to 0 only from (dt / window) x the
  recent peak speed;
- nonzero, unchanged for ``frozen_time`` since it took its value, and agreeing
  then: a frozen sensor (SENSOR_FAULT). A reading that disagreed from the start is
  a rotor that cannot follow (degraded, current-limited), not a sensor;
- the wrong sign while the command drives the rotor: reversed wiring (REVERSED).

Each must persist ``detection_time``. A stop or a wrong sign counts only once the
command has asked for that speed (beyond the band, that sign) for ``command_lag``:
a driver that applies a command late -- a stalled process -- delays the real
rotor by more than any transient tolerance. A rotor commanded into the dead zone
is coasting to rest at a rate its (possibly degraded) load sets, so it gives no
evidence of a stop.

Slower, the efficiency -- the squared slope of a forgetting (``efficiency_window``)
least-squares fit through the origin of steady readings against the expected ones,
i.e. measured over expected thrust -- marks a thruster DEGRADED below
``degraded_efficiency`` and FAILED below ``failed_efficiency``, once below for
detection_time + efficiency_window / 2 (so that a fault with a quicker
signature is named by it).

Hysteresis and recovery: a flagged thruster is reinstated (OK) only after it has
behaved -- commanded, reading as expected, efficiency at least
``recovered_efficiency`` -- for ``recovery_time`` without a break. A thruster
nobody commands cannot show that it behaves, so one excluded from the allocation
(capacity 0: failed, reversed) stays excluded until it is commanded again.

At rest a dead Hall sensor and a dead rotor read the same; commanded later, such a
thruster is taken as FAILED, the safe verdict (the allocator stops using it, so
its thrust is then truly zero).

Thrust estimate: T = k w|w| from the reading (ESC: the model's curve), except for a
thruster whose sensor is faulty or suspect (from the very reading that shows it), which gets
the thrust its command implies through the model, as the sensor would have read it -- so a
sensor fault does not make the wrench estimate jump.

numpy, with the per-reading arithmetic on Python floats (``fault_evidence``, the model's steps
in ``response_model``); decisions (``_decide``, rare) stay numpy. "Any nonzero" is
``np.count_nonzero``: ``ndarray.any`` goes through numpy's Python layer (2.3 against 0.6 us
on eight elements; py-spy had it at a tenth of the estimator's samples at 100 Hz). No rclpy.
"""

from __future__ import annotations

import numpy as np

from ..vehicle.config import SystemConfig
from .fault_evidence import DEGRADED, FAILED, OK, REVERSED, SENSOR_FAULT, estimates, evidence
from ..models import VOLTAGE_LIMIT
from ..models.response_model import (ESC_ELECTRICAL_DAMPING, MODEL_STEP, drive_state, esc_targets,
                                     model_steps)
from ..allocation.supply import SUPPLY_RESOLUTION
from ..models.thruster_model import ThrusterModels

DECISION_NAMES = ('ok', 'degraded', 'failed', 'sensor_fault', 'reversed')
# diagnostic_msgs/DiagnosticStatus levels: OK 0, WARN 1, ERROR 2
DECISION_LEVELS = (0, 1, 2, 1, 2)

MAX_GAP = 1.0  # s without readings after which the model restarts from the reading
# Below this fraction of the top speed a reading says little about health or efficiency.
ACTIVE_FRACTION = 0.1
MAX_PENDING = 256  # queued commands kept while no reading arrives
# Why a thruster has its decision (FaultDetector.cause); {efficiency} is filled in.
CAUSES = ('', 'no shaft speed while commanded',
          'efficiency {efficiency:.2f} below failed_efficiency',
          'efficiency {efficiency:.2f} (measured / expected thrust)',
          'Hall reading fell to 0 faster than the rotor can stop (dead sensor); thrust '
          'estimated from the command',
          'Hall reading frozen while the command changed; thrust estimated from the command',
          'the shaft turns against the command')
(_NO_CAUSE, _NO_SPEED, _LOW_EFFICIENCY_FAILED, _LOW_EFFICIENCY, _SENSOR_DEAD, _SENSOR_FROZEN,
 _AGAINST) = range(len(CAUSES))


class FaultDetector:
    """Per-thruster decisions from voltage commands and Hall shaft-speed readings.

    Feed ``command(t, voltage)`` and ``update(t, speed)`` with times in seconds on
    one clock (the node: command arrival and reading stamps). After ``update``,
    ``thrust`` is the thrust estimate and ``decision`` / ``capacity`` the verdict.
    """

    def __init__(self, cfg: SystemConfig):
        self.names = cfg.names
        self.n = n = len(cfg.thrusters)
        self.measured_supply: float | None = None  # battery V; None: each nominal supply
        self.supply_updates = 0  # times the ESC models were re-derived at a new supply
        self.reconfigure(cfg)
        # decisions and their evidence
        self.decision = np.full(n, OK)
        self.cause = np.zeros(n, dtype=int)
        self.detections = np.zeros(n, dtype=int)
        self.efficiency = np.ones(n)
        self.efficiency_known = np.zeros(n, dtype=bool)
        self.healthy_time = np.zeros(n)
        # the evidence's running state: lists, as fault_evidence.evidence keeps it
        self._sxx = [0.0] * n
        self._sxy = [0.0] * n
        self._low_time = [0.0] * n
        self._stuck_time = [0.0] * n
        self._sensor_time = [0.0] * n
        self._reversed_time = [0.0] * n
        self._evidence_pending = False
        self._drop_latched = [False] * n
        self._run_start = [0.0] * n
        self._run_agreed = [True] * n
        self._run_drive = [0.0] * n
        # latest outputs
        self.measured = np.zeros(n)
        # lists, as the evidence gives them; the properties of the same names are arrays
        self._expected = [0.0] * n  # what the Hall sensor should read
        self._residual = [0.0] * n
        self._band = [self.speed_noise] * n
        self._sensor_suspect = [False] * n
        self.thrust = np.zeros(n)
        self.expected_thrust = np.zeros(n)
        self.changed = np.zeros(n, dtype=bool)
        self.updates = 0
        # command and model state
        self._pending: list[tuple[float, np.ndarray]] = []
        self._last_command_time: float | None = None
        self._started = False
        self._set_voltage(np.zeros(n))

    def reconfigure(self, cfg: SystemConfig) -> None:
        """New model coefficients and thresholds; decisions and evidence are kept."""
        if cfg.names != self.names:
            raise ValueError('FaultDetector.reconfigure: the thruster names changed')
        d = cfg.detector
        models = ThrusterModels.from_config(cfg)
        self.models = models
        kf, kr = models.forward_thrust_coeff, models.reverse_thrust_coeff
        self.top_speed = np.sqrt(models.max_forward_thrust / kf)
        self.active_speed = ACTIVE_FRACTION * self.top_speed
        gain_fwd = models.forward_slope / kf  # (rad/s)^2 of steady speed per volt
        gain_rev = models.reverse_slope / kr
        self.a_fwd = 1.0 / (2.0 * cfg.column('time_constant') * self.top_speed)
        self.a_rev = self.a_fwd * gain_fwd / gain_rev
        self.accel_per_volt = self.a_fwd * gain_fwd
        self.offset = models.voltage_offset
        self.dz_fwd, self.dz_rev = models.forward_deadzone, models.reverse_deadzone
        # the model's per-thruster coefficients as its loops take them
        self._thrust_coefficients = (kf.tolist(), kr.tolist())
        self._coefficients = [c.tolist() for c in (
            self.offset, self.dz_fwd, self.dz_rev, self.accel_per_volt, self.a_fwd, self.a_rev)]
        # ESC thrusters: the steady speed at the present supply (set_supply); thrusters with
        # the same curve share one evaluation
        self._esc_groups: dict = {}
        for i, curve in enumerate(models.esc_curves):
            if curve is not None:
                key = (curve.supply_voltages.tobytes(), curve.input_knots.tobytes(),
                       curve.speed_table.tobytes(), float(models.supply_voltage[i]))
                self._esc_groups.setdefault(key, (curve, float(models.supply_voltage[i]),
                                                  []))[2].append(i)
        self.supply = models.supply_voltage.copy()  # V each ESC model is at (NaN: lines)
        self._esc = [None] * self.n
        # the rotor's damping as model_steps takes it; an ESC rotor's split (response_model)
        e = ESC_ELECTRICAL_DAMPING
        tau = cfg.column('time_constant').tolist()
        kinds = [c is not None for c in models.esc_curves]
        self._rotor = (
            [a * (1.0 - e) if esc else a for a, esc in zip(self._coefficients[4], kinds)],
            [a * (1.0 - e) if esc else a for a, esc in zip(self._coefficients[5], kinds)],
            [e / t if esc else 0.0 for t, esc in zip(tau, kinds)])
        self._esc_kind = [c is not None for c in models.esc_curves]
        self._derive_esc(force=True)
        window_steps = max(1, int(round(cfg.speed_window / MODEL_STEP)))
        if getattr(self, 'window_steps', window_steps) != window_steps:
            self._started = False  # the rings change size: restart from the next reading
        self.window_steps = window_steps
        self.window = window_steps * MODEL_STEP
        self.command_timeout = cfg.command_timeout
        self.ramp_step = cfg.watchdog_ramp_rate * MODEL_STEP
        self.detection_time = d.detection_time
        self.command_lag = d.command_lag
        self.recovery_time = d.recovery_time
        self.speed_tolerance = d.speed_tolerance
        self.speed_noise = d.speed_noise
        self.timing_tolerance = d.timing_tolerance
        self.frozen_time = d.frozen_time
        self.efficiency_window = d.efficiency_window
        self.efficiency_delay = d.detection_time + 0.5 * d.efficiency_window
        self.degraded_efficiency = d.degraded_efficiency
        self.recovered_efficiency = d.recovered_efficiency
        self.failed_efficiency = d.failed_efficiency
        self._thresholds = tuple(float(v) for v in (
            self.window, self.timing_tolerance, self.speed_noise, self.speed_tolerance,
            self.frozen_time, self.command_lag, self.efficiency_window,
            self.recovered_efficiency, self.degraded_efficiency, self.efficiency_delay))
        if hasattr(self, 'voltage'):
            self._set_voltage(self.voltage)  # the offsets and dead zones may have moved

    def set_supply(self, supply: float | None) -> bool:
        """The battery voltage the ESC thrusters run on now (V; None: each one's nominal
        ``supply_voltage``, as before any reading or after it went stale): their expected
        speed follows it. The models are re-derived only for a change of SUPPLY_RESOLUTION
        or more; True if they were."""
        self.measured_supply = None if supply is None else float(supply)
        if not self._derive_esc():
            return False
        self.supply_updates += 1
        self._set_voltage(self.voltage)
        return True

    def _derive_esc(self, force: bool = False) -> bool:
        changed = False
        a_fwd, a_rev, damping = self._rotor
        for curve, nominal, members in self._esc_groups.values():
            s = nominal if self.measured_supply is None else self.measured_supply
            if not force and abs(s - self.supply[members[0]]) < SUPPLY_RESOLUTION:
                continue
            targets = esc_targets(curve, s)
            for i in members:
                self.supply[i] = s
                self._esc[i] = (a_fwd[i], a_rev[i], damping[i], *targets)
            changed = True
        return changed

    # --- inputs -------------------------------------------------------------------------

    def command(self, t: float, voltage: np.ndarray) -> None:
        """A voltage command that reached the amplifiers at time ``t`` (s)."""
        # minimum/maximum: np.clip's own Python layer costs more than the two ufuncs
        v = np.minimum(np.maximum(np.asarray(voltage, dtype=float), -VOLTAGE_LIMIT),
                       VOLTAGE_LIMIT)
        self._pending.append((float(t), v))
        if len(self._pending) > MAX_PENDING:
            del self._pending[:MAX_PENDING // 2]

    def update(self, t: float, speed: np.ndarray) -> bool:
        """A Hall reading (rad/s) sampled at ``t``; True if a decision changed."""
        speed = np.array(speed, dtype=float)  # our own copy, as the kernels take it
        t = float(t)
        if not self._started or t < self._time - MAX_GAP or t - self._time > MAX_GAP:
            self._restart(t, speed)
        dt = min(max(t - self._last_reading_time, 0.0), MAX_GAP)
        for t_cmd, v in self._take_commands(t):
            self._advance_to(t_cmd)
            self._set_voltage(v)
            self._last_command_time = t_cmd
        self._advance_to(t)
        self._evaluate(t, dt, speed)
        self._last_reading_time = t
        self.updates += 1
        return bool(np.count_nonzero(self.changed))

    @property
    def capacity(self) -> np.ndarray:
        """Available thrust capacity 0..1 per thruster (what the allocator consumes)."""
        if not np.count_nonzero(self.decision):  # every thruster OK (0): the common case
            return np.ones(self.n)
        degraded = np.round(np.clip(self.efficiency, 0.0, 1.0), 2)
        return np.select([self.decision == DEGRADED,
                          (self.decision == FAILED) | (self.decision == REVERSED)],
                         [degraded, 0.0], 1.0)

    # --- expected-response model ----------------------------------------------------------

    def _restart(self, t: float, speed: np.ndarray) -> None:
        """Start the model from the reading, as if the rotor had been turning steadily."""
        self._started = True
        self._time = t
        self._last_reading_time = t
        self.speed = speed.copy()
        length = 2 * self.window_steps + 1
        self._step_count = 0
        ages = (length - np.arange(length)) % length  # slot j holds step -ages[j]
        self._angle = np.zeros(self.n)
        self._angle_ring = -np.outer(ages * MODEL_STEP, speed)
        self._speed_ring = np.tile(speed, (length, 1))
        self._reading_ring = np.tile(np.abs(speed), (length, 1))
        self._held_reading = np.abs(speed)
        self.measured = speed.copy()
        self._run_start = [t] * self.n
        self._run_agreed = [True] * self.n
        self._run_drive = list(self._drive)
        self._drop_latched = [False] * self.n
        self._asked_since = [t - self.command_lag] * self.n  # as if turning steadily
        self._asked_sign = np.sign(speed).tolist()

    def _take_commands(self, t: float) -> list[tuple[float, np.ndarray]]:
        """Pending commands up to ``t`` in time order (a late one applies at once)."""
        if not self._pending:
            return []
        due = [c for c in self._pending if c[0] <= t]
        self._pending = [c for c in self._pending if c[0] > t]
        due.sort(key=lambda c: c[0])
        return due

    def _advance_to(self, t: float) -> None:
        steps = int((t - self._time) / MODEL_STEP + 1e-9)
        while steps > 0:
            steps -= self._steps_at_constant_voltage(steps)
            if steps > 0:  # the watchdog ramp moves the voltage in this step
                self._step()
                steps -= 1

    def _steps_at_constant_voltage(self, count: int) -> int:
        """Up to ``count`` steps of ``_step`` while the watchdog ramp leaves the voltage
        alone; how many were taken.

        ``response_model.model_steps`` does the arithmetic, all ``count`` steps in one call
        (a thousand steps a second).
        """
        h = MODEL_STEP
        time_ = self._time
        last = self._last_command_time
        ramps = last is not None and bool(np.count_nonzero(self.voltage))
        k = 0
        while k < count and not (ramps and time_ + h - last > self.command_timeout):
            time_ += h
            k += 1
        if not k:
            return 0
        self._run_model(k)
        self._time = time_
        return k

    def _run_model(self, k: int) -> None:
        """``k`` model steps at the present voltage, into the state and the rings."""
        self.speed, self._angle = model_steps(
            k, MODEL_STEP, self._step_count, self.speed, self._angle, self._start,
            self._push_fwd, self._push_rev, *self._rotor, self._held_reading,
            self._angle_ring, self._speed_ring, self._reading_ring)
        self._step_count += k

    def _set_voltage(self, voltage: np.ndarray) -> None:
        self.voltage = voltage
        offset, dz_fwd, dz_rev, accel_per_volt = self._coefficients[:4]
        # lists: only the per-reading loops read them
        self._drive, self.commanded, self._start, self._push_fwd, self._push_rev = drive_state(
            voltage, offset, dz_fwd, dz_rev, accel_per_volt, self._esc)

    def _step(self) -> None:
        """One step in which the driver's watchdog may ramp a silent command toward 0 V."""
        self._time += MODEL_STEP
        if (self._last_command_time is not None
                and self._time - self._last_command_time > self.command_timeout
                and np.count_nonzero(self.voltage)):
            self._set_voltage(np.sign(self.voltage)
                              * np.maximum(np.abs(self.voltage) - self.ramp_step, 0.0))
        self._run_model(1)

    # --- evidence and decisions -----------------------------------------------------------

    def _evaluate(self, t: float, dt: float, reading: np.ndarray) -> None:
        """Evidence from this reading (``fault_evidence.evidence``), then the decisions."""
        length = len(self._angle_ring)
        old = (self._step_count - self.window_steps) % length
        (expected, residual, band, suspect, by_efficiency, latched, self.speed,
         self.efficiency, self.efficiency_known, self.healthy_time, self._evidence_pending,
         decide) = evidence(
            t, dt, reading, self._angle, self._angle_ring[old], self.speed,
            self._speed_ring[old], self._speed_ring, self._reading_ring, self.commanded,
            self._drive, self._esc_kind, self.decision, self.measured, self._evidence_pending,
            self._asked_since, self._asked_sign, self._run_start, self._run_agreed,
            self._run_drive,
            self._drop_latched, self._sensor_time, self._stuck_time, self._reversed_time,
            self._sxx, self._sxy, self._low_time, self.efficiency, self.efficiency_known,
            self.healthy_time, self.active_speed, self.top_speed, self._thresholds)
        if decide:
            self._decide(self.decision, by_efficiency, latched)
        else:
            self.changed = np.zeros(self.n, dtype=bool)
        self.measured = reading
        self._expected = expected
        self._residual = residual
        self._band = band
        self._sensor_suspect = suspect
        self.expected_thrust, self.thrust, self._held_reading = estimates(
            reading, expected, suspect, self.decision, *self._thrust_coefficients)
        esc = [i for i, curve in enumerate(self.models.esc_curves) if curve is not None]
        if esc:  # ESC thrusters: thrust from speed on the model's curve, not k w|w|
            self.expected_thrust[esc] = self.models.thrust_from_speed(expected)[esc]
            self.thrust[esc] = np.where(suspect, self.expected_thrust,
                                        self.models.thrust_from_speed(reading))[esc]

    def _decide(self, decision: np.ndarray, by_efficiency: np.ndarray,
                latched: np.ndarray) -> None:
        new = decision.copy()
        cause = self.cause.copy()
        for kind, why, threshold in ((DEGRADED, _LOW_EFFICIENCY, self.degraded_efficiency),
                                     (FAILED, _LOW_EFFICIENCY_FAILED, self.failed_efficiency)):
            hit = by_efficiency & (self.efficiency < threshold)
            new, cause = np.where(hit, kind, new), np.where(hit, why, cause)
        recovered = (decision != OK) & (self.healthy_time >= self.recovery_time)
        new, cause = np.where(recovered, OK, new), np.where(recovered, _NO_CAUSE, cause)
        sensor_why = np.where(latched, _SENSOR_DEAD, _SENSOR_FROZEN)
        for kind, why, timer in ((FAILED, _NO_SPEED, self._stuck_time),
                                 (REVERSED, _AGAINST, self._reversed_time),
                                 (SENSOR_FAULT, sensor_why, self._sensor_time)):
            hit = np.array(timer) >= self.detection_time
            new, cause = np.where(hit, kind, new), np.where(hit, why, cause)
        changed = new != decision
        faulted = changed & (new != OK)
        self.detections += faulted
        self.healthy_time = np.where(faulted, 0.0, self.healthy_time)
        # readings taken while the sensor was failing say nothing about efficiency
        into_sensor = changed & (new == SENSOR_FAULT)
        self._sxx = np.where(into_sensor, 0.0, self._sxx).tolist()
        self._sxy = np.where(into_sensor, 0.0, self._sxy).tolist()
        self.decision = new
        self.cause = cause
        self.changed = changed

    # --- reporting --------------------------------------------------------------------------

    @property
    def expected(self) -> np.ndarray:
        """The Hall reading the model expects (rad/s), of the latest reading."""
        return np.array(self._expected)

    @property
    def residual(self) -> np.ndarray:
        """Reading minus expected reading (rad/s)."""
        return np.array(self._residual)

    @property
    def band(self) -> np.ndarray:
        """Half-width of the agreement band around the expected reading (rad/s)."""
        return np.array(self._band)

    @property
    def sensor_suspect(self) -> np.ndarray:
        """Whether the thrust estimate comes from the command (the sensor is not trusted)."""
        return np.array(self._sensor_suspect, dtype=bool)

    def describe(self, i: int) -> tuple[int, str, dict]:
        """(level 0/1/2, message, key/values) of thruster ``i`` for diagnostics."""
        kind = int(self.decision[i])
        eff = float(self.efficiency[i])
        values = {
            'decision': DECISION_NAMES[kind],
            'cause': CAUSES[int(self.cause[i])].format(efficiency=eff),
            'capacity': f'{self.capacity[i]:.2f}',
            'efficiency': f'{eff:.3f}' if self.efficiency_known[i] else 'unknown',
            'speed_measured': f'{self.measured[i]:.2f}',
            'speed_expected': f'{self._expected[i]:.2f}',
            'speed_residual': f'{self._residual[i]:.2f}',
            'speed_tolerance_band': f'{self._band[i]:.2f}',
            'thrust_estimate': f'{self.thrust[i]:.2f}',
            'thrust_expected': f'{self.expected_thrust[i]:.2f}',
            'sensor_suspect': bool(self._sensor_suspect[i]),
            'healthy_time': f'{self.healthy_time[i]:.2f}',
            'detections': int(self.detections[i]),
        }
        message = DECISION_NAMES[kind].replace('_', ' ')
        if kind != OK:
            message += ': ' + values['cause']
        return DECISION_LEVELS[kind], message, values
