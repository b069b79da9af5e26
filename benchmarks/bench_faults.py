#!/usr/bin/env python3
"""Fault-detection benchmark: detection latency, false alarms, post-fault wrench error.

Closed loop without ROS, deterministic for a seed: random feasible command steps
-> allocator (with the detector's availability as capacity) -> simulated
amplifiers and rotors (ThrusterSimulation, the driver's model) -> Hall readings
at the driver's publish rate -> FaultDetector. Each command reaches the detector
with a random delay against the amplifier (``--jitter``), as two DDS subscribers
see it.

    python benchmarks/bench_faults.py                  # per-fault table + 60 s no-fault run
    python benchmarks/bench_faults.py --trials 2 --no-fault-duration 120
    python benchmarks/bench_faults.py --ros 60 --faults    # the no-fault run on the real nodes
    python benchmarks/bench_faults.py --config config/bluerov2_heavy.yaml   # ESC, sagging battery

ESC thrusters (``model: esc``, ``sim.kind: esc``, e.g. the BlueROV2 Heavy) run on the
driver's battery model (``battery.*``: its OCV curve and internal resistance), discharged
over each run so that its open-circuit voltage falls from full (16.8 V) to empty (13 V)
from the first reading to the last, on top of the sag of its internal resistance under
each load. Its terminal voltage reaches the allocator (supply compensation) and the
detector as ``battery_state`` does, at ``battery.publish_rate`` through
``supply.SupplyTracker``; ``--detector-supply nominal`` keeps the detector at the
nominal ``supply_voltage`` (no battery_state), and the no-fault run is printed both ways.
Commands then stay within what the thrusters give at the present supply.

``--ros SECONDS`` also runs the three node executables (build and source
scripts/ros_env.sh first) on random command steps for that long and counts the
estimator's non-ok thruster statuses and reduced availabilities: real DDS
timing and whatever else loads the machine.

Per fault kind, one trial per thruster (x ``--trials``): the fault is injected
at a random time into a run of random command steps that stay attainable without
that thruster. Latency: injection to the expected decision (stuck -> failed,
efficiency -> degraded, hall_dead / hall_frozen -> sensor_fault, reversed ->
reversed, current_limit -> degraded; a frozen sensor shows only once the command
moves, a lowered current limit only when commanded beyond it). Wrong: the
thruster's first decision was another one. False alarms: any decision other than
ok of a healthy thruster, or of the faulty one before the fault. Wrench errors,
relative to the commanded wrench norm after the fault, medians over every
command step but its first ``--settle`` seconds: estimate = |estimated - true|
(and its maximum: an estimate that jumps at the fault would show there),
achieved = |true - commanded| with the availability fed to the allocator and,
for comparison, without it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dataclasses import replace  # noqa: E402

from sauvim_thrusters.allocation.allocator import make_allocator  # noqa: E402
from sauvim_thrusters.plant.battery import Battery  # noqa: E402
from sauvim_thrusters.vehicle.config import load_config  # noqa: E402
from sauvim_thrusters.estimation.fault_detection import (DECISION_NAMES, DEGRADED, FAILED, OK,  # noqa: E402
                                                         REVERSED, SENSOR_FAULT, FaultDetector)
from sauvim_thrusters.plant.simulation import Fault, ThrusterSimulation  # noqa: E402
from sauvim_thrusters.allocation.supply import SupplyTracker, plausible_range  # noqa: E402
from sauvim_thrusters.models.thruster_model import ThrusterModels  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'sauvim.yaml'
FAULTS = (('stuck', 1.0, FAILED), ('efficiency', 0.5, DEGRADED),
          ('hall_dead', 1.0, SENSOR_FAULT), ('hall_frozen', 1.0, SENSOR_FAULT),
          ('reversed', 1.0, REVERSED), ('current_limit', 0.3, DEGRADED))
COMMAND_PERIOD = 0.02  # s, the controller's rate into the allocator
STEP_RANGE = (0.3, 2.0)  # s a command step is held
THRUST_FRACTION = 0.9  # commands use up to this fraction of each thruster's range
# --ros with ESC thrusters: the driver's battery capacity per second of run (Ah/s), so that
# the random steps (30-80 A) run it from full to about empty
ROS_AH_PER_SECOND = 0.01


class ClosedLoop:
    """Allocator, simulated thrusters and detector, stepped together; with ESC thrusters, the
    battery discharged over ``duration`` (module doc)."""

    def __init__(self, cfg, rng: np.random.Generator, jitter: float, use_availability: bool,
                 duration: float = 0.0, detector_supply: str = 'battery'):
        self.cfg = cfg
        self.rng = rng
        self.jitter = jitter
        self.use_availability = use_availability
        self.models = ThrusterModels.from_config(cfg)
        plants = cfg.require_plants()
        esc = any(getattr(p, 'kind', 'amplifier') == 'esc' for p in plants)
        self.battery = Battery(cfg.battery) if esc else None
        self.sag_duration = duration
        self.sim = ThrusterSimulation(plants, 1.0 / cfg.simulation_rate,
                                      cfg.speed_window, seed=int(rng.integers(1 << 30)),
                                      battery=self.battery)
        self.detector = FaultDetector(cfg)
        self.capacity = np.ones(len(cfg.thrusters))
        self.allocator = make_allocator(cfg, self.capacity)
        self.publish_period = 1.0 / cfg.publish_rate
        self.t = 0.0
        self._next_command = 0.0
        self._next_reading = self.publish_period
        self._next_battery = 0.0 if esc else np.inf
        self.wrench = np.zeros(6)
        # battery_state as the allocator and the estimator take it (the estimator follows
        # the battery whatever supply.compensation says: it models the real rotor)
        low, high = plausible_range(cfg.supply, self.models.esc_curves)
        self.allocator_supply = SupplyTracker(cfg.supply, low, high)
        self.detector_supply = (SupplyTracker(replace(cfg.supply, compensation=True), low, high)
                                if detector_supply == 'battery' else None)
        self.nominal_supply = self.models.supply_voltage.copy()
        self.supply_readings: list[float] = []

    def run_until(self, t_end: float, on_reading) -> None:
        while self.t < t_end - 1e-9:
            t_next = min(self._next_command, self._next_reading, self._next_battery)
            if self.battery is not None:
                self._discharge()
            self.sim.advance_to(t_next)
            self.t = t_next
            if abs(self.t - self._next_battery) < 1e-9:
                self._battery_state()
                self._next_battery += 1.0 / self.cfg.battery.publish_rate
            if abs(self.t - self._next_command) < 1e-9:
                self._command()
                self._next_command += COMMAND_PERIOD
            if abs(self.t - self._next_reading) < 1e-9:
                self.detector.update(self.t, self.sim.measured_speed)
                capacity = self.detector.capacity
                if self.use_availability and np.any(capacity != self.capacity):
                    self.capacity = capacity
                    self.allocator = make_allocator(self.cfg, capacity)
                    if self.allocator_supply.supply is not None:
                        self.allocator.set_bounds(*self.bounds())
                on_reading(self)
                self._next_reading += self.publish_period

    def _discharge(self) -> None:
        """The charge used at this time of the run: full at 0, empty at ``sag_duration``
        (the OCV curve from full to empty), whatever the thrusters drew."""
        fraction = min(self.t / self.sag_duration, 1.0) if self.sag_duration > 0.0 else 0.0
        self.battery.charge_used = fraction * self.battery.capacity

    def _battery_state(self) -> None:
        """A battery_state reading: the allocator's supply compensation and the detector."""
        voltage = float(self.battery.voltage())
        self.supply_readings.append(voltage)
        for tracker in (self.allocator_supply, self.detector_supply):
            if tracker is None or tracker.validate(voltage) is not None:
                continue
            if not tracker.reading(voltage, self.t):
                continue
            if tracker is self.detector_supply:
                self.detector.set_supply(tracker.supply)
            else:  # as allocator_node._apply_supply
                self.models.set_supply_voltage(np.where(np.isnan(self.nominal_supply), np.nan,
                                                        tracker.supply))
                if not self.allocator.set_bounds(*self.bounds()):
                    self.allocator = make_allocator(self.cfg, self.capacity)
                    self.allocator.set_bounds(*self.bounds())

    def limits(self):
        """(max reverse, max forward) thrust at the present supply; None: the config's."""
        return None if self.battery is None else self.models.thrust_limits()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Thrust bounds at the present supply, scaled by the capacity."""
        reverse, forward = self.models.thrust_limits()
        return -reverse * self.capacity, forward * self.capacity

    def _command(self) -> None:
        voltage = self.models.thrust_to_voltage(self.allocator.allocate(self.wrench).thrust)
        self.sim.set_voltage(voltage)
        delay = self.rng.uniform(-self.jitter, self.jitter)
        self.detector.command(self.t + delay, voltage)

    @property
    def true_wrench(self) -> np.ndarray:
        return self.cfg.geometry.full @ self.sim.thrust

    @property
    def estimated_wrench(self) -> np.ndarray:
        return self.cfg.geometry.full @ self.detector.thrust


def expected_decision(cfg, kind: str) -> int:
    """The decision a fault should get. A dead ESC telemetry reads 0 at once, as a stuck
    rotor does (the telemetry is a 10 ms mean, and the stall protection stops the motor):
    the speed alone cannot tell them apart, so it is taken as failed, the safe verdict."""
    if kind == 'hall_dead' and any(t.esc is not None for t in cfg.thrusters):
        return FAILED
    return {k: e for k, _, e in FAULTS}[kind]


def fault_value(cfg, kind: str, value: float) -> float:
    """The fault's fraction; an ESC's current_limit is its supply (a bad connector), where 0.3
    leaves next to no thrust (a failed thruster): 0.6 there."""
    if kind == 'current_limit' and any(t.esc is not None for t in cfg.thrusters):
        return 0.6
    return value


def random_wrench(cfg, rng, exclude: int | None = None, limits=None) -> np.ndarray:
    """A wrench the thrusters produce at up to THRUST_FRACTION of their range (``limits``:
    (max reverse, max forward) thrusts, default the config's)."""
    reverse, forward = limits or (cfg.column('max_reverse_thrust'),
                                  cfg.column('max_forward_thrust'))
    lo = -reverse * THRUST_FRACTION
    hi = forward * THRUST_FRACTION
    thrust = rng.uniform(lo, hi) * (rng.random(len(lo)) < 0.8)
    if exclude is not None:
        thrust[exclude] = 0.0
    return cfg.geometry.full @ thrust


def run_steps(loop: ClosedLoop, t_end: float, rng, exclude, on_reading) -> None:
    while loop.t < t_end - 1e-9:
        loop.wrench = random_wrench(loop.cfg, rng, exclude, loop.limits())
        loop.step_start = loop.t
        loop.run_until(min(t_end, loop.t + rng.uniform(*STEP_RANGE)), on_reading)


def fault_trial(cfg, seed: int, index: int, kind: str, value: float, jitter: float,
                settle: float, use_availability: bool, detector_supply: str = 'battery'
                ) -> dict:
    rng = np.random.default_rng(seed)
    loop = ClosedLoop(cfg, rng, jitter, use_availability, detector_supply=detector_supply)
    loop.step_start = 0.0
    t_fault = float(rng.uniform(3.0, 6.0))
    t_end = t_fault + 6.0
    loop.sag_duration = t_end  # the battery runs from full to empty over the trial
    out = {'latency': None, 'first': None, 'false_alarms': 0, 'estimate': [], 'achieved': [],
           'reallocated': False}
    previous = np.full(len(cfg.thrusters), OK)
    expected = expected_decision(cfg, kind)

    def on_reading(lp: ClosedLoop):
        after = lp.t >= t_fault
        if after and lp.sim.faults[index].kind == 'none':
            lp.sim.set_fault(index, Fault(kind, value))  # in the middle of a command step
        decision = lp.detector.decision
        raised = (decision != OK) & (decision != previous)
        for j in np.flatnonzero(raised):
            if j == index and after:
                if out['first'] is None:
                    out['first'] = int(decision[j])
            else:
                out['false_alarms'] += 1
        if after and out['latency'] is None and decision[index] == expected:
            out['latency'] = lp.t - t_fault
        previous[:] = decision
        out['reallocated'] |= bool(np.any(lp.capacity != 1.0))
        norm = np.linalg.norm(lp.wrench)
        if after and lp.t - lp.step_start >= settle and norm > 1.0:
            true = lp.true_wrench
            out['estimate'].append(np.linalg.norm(lp.estimated_wrench - true) / norm)
            out['achieved'].append(np.linalg.norm(true - lp.wrench) / norm)

    run_steps(loop, t_end, rng, index, on_reading)
    return out


def no_fault_run(cfg, seed: int, duration: float, jitter: float, settle: float,
                 detector_supply: str = 'battery') -> dict:
    rng = np.random.default_rng(seed)
    loop = ClosedLoop(cfg, rng, jitter, True, duration, detector_supply)
    loop.step_start = 0.0
    stats = {'false_alarms': 0, 'readings': 0, 'steps': 0, 'worst_ratio': 0.0,
             'estimate': [], 'achieved': [], 'alarms': {}, 'loop': loop}
    previous = np.full(len(cfg.thrusters), OK)
    esc = np.array([kind == 'esc' for kind in loop.models.kinds])

    def on_reading(lp: ClosedLoop):
        decision = lp.detector.decision
        raised = (decision != OK) & (decision != previous)
        stats['false_alarms'] += int(np.count_nonzero(raised))
        for j in np.flatnonzero(raised):
            name = DECISION_NAMES[decision[j]]
            stats['alarms'][name] = stats['alarms'].get(name, 0) + 1
        previous[:] = decision
        stats['readings'] += 1
        # an idle ESC thruster's reading is no evidence (fault_detection's module doc)
        judged = np.array(lp.detector.commanded) | ~esc
        stats['worst_ratio'] = max(stats['worst_ratio'], float(np.max(
            np.abs(lp.detector.residual) / lp.detector.band, where=judged, initial=0.0)))
        norm = np.linalg.norm(lp.wrench)
        if lp.t - lp.step_start >= settle and norm > 1.0:
            true = lp.true_wrench
            stats['estimate'].append(np.linalg.norm(lp.estimated_wrench - true) / norm)
            stats['achieved'].append(np.linalg.norm(true - lp.wrench) / norm)

    while loop.t < duration - 1e-9:
        loop.wrench = random_wrench(cfg, rng, None, loop.limits())
        loop.step_start = loop.t
        stats['steps'] += 1
        loop.run_until(min(duration, loop.t + rng.uniform(*STEP_RANGE)), on_reading)
    return stats


def detector_cost(cfg, seconds: float = 2.0) -> tuple[float, float]:
    """Median and p99 of FaultDetector.update (us) at the configured reading rate."""
    rng = np.random.default_rng(0)
    loop = ClosedLoop(cfg, rng, 0.0, True)
    loop.step_start = 0.0
    times = []
    det = loop.detector
    original = det.update

    def timed(t, speed):
        t0 = time.perf_counter()
        original(t, speed)
        times.append(time.perf_counter() - t0)
    det.update = timed
    run_steps(loop, seconds, rng, None, lambda lp: None)
    us = np.array(times) * 1e6
    return float(np.median(us)), float(np.percentile(us, 99))


def ros_no_fault_run(cfg, seed: int, duration: float, config: str) -> dict:
    """Random command steps through the real nodes; the estimator's verdicts counted. With
    ESC thrusters the driver's battery is made small enough (ROS_AH_PER_SECOND) to run down
    over the run, and the battery_state voltages are reported."""
    import os
    import threading

    from harness import temporary_ros_log_dir
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 200))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    temporary_ros_log_dir('sauvim_bench_faults_')
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import BatteryState, JointState
    from support import Pipeline, Probe, wait_until, wrench_msg
    from geometry_msgs.msg import WrenchStamped

    rng = np.random.default_rng(seed)
    rclpy.init()
    probe = Probe('bench_faults')
    stats = {'steps': 0, 'alarms': 0, 'reduced_availability': 0, 'statuses': 0}
    esc = any(t.esc is not None for t in cfg.thrusters)
    params = {'battery.capacity': ROS_AH_PER_SECOND * duration} if esc else {}
    try:
        with Pipeline(params_file=config, params=params):
            probe.subscribe(DiagnosticArray, '/diagnostics')
            probe.subscribe(JointState, 'thrusters/availability')
            probe.subscribe(BatteryState, 'battery_state')
            pub = probe.publisher(WrenchStamped, 'cmd_wrench')
            if not wait_until(lambda: pub.get_subscription_count() > 0, 30):
                raise RuntimeError('allocator_node did not come up')
            wrench = [np.zeros(6)]
            running = [True]

            def command():
                while running[0]:
                    pub.publish(wrench_msg(wrench[0], 'base_link',
                                           probe.node.get_clock().now().to_msg()))
                    time.sleep(COMMAND_PERIOD)
            thread = threading.Thread(target=command, daemon=True)
            thread.start()
            time.sleep(2.0)
            t_start = time.monotonic()
            while time.monotonic() - t_start < duration:
                wrench[0] = random_wrench(cfg, rng)
                stats['steps'] += 1
                time.sleep(rng.uniform(*STEP_RANGE))
            time.sleep(1.5)
            running[0] = False
            thread.join(2.0)
            for msg in probe.since('/diagnostics', t_start):
                for status in msg.status:
                    if status.name.startswith('estimator_node: thruster '):
                        stats['statuses'] += 1
                        if status.level != b'\x00':
                            stats['alarms'] += 1
                            stats.setdefault('examples', set()).add(
                                f'{status.name}: {status.message}')
            stats['reduced_availability'] = sum(
                int(any(v < 1.0 for v in m.effort))
                for m in probe.since('thrusters/availability', t_start))
            stats['battery'] = [m.voltage for m in probe.since('battery_state', t_start)]
    finally:
        probe.close()
        rclpy.try_shutdown()
    return stats


def fmt(values, scale=1.0, digits=1) -> str:
    if not values:
        return '-'
    return f'{np.median(values) * scale:.{digits}f}'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--config', default=str(CONFIG))
    parser.add_argument('--trials', type=int, default=1, help='trials per thruster and fault')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--jitter', type=float, default=0.005,
                        help='command arrival jitter between amplifier and detector (s)')
    parser.add_argument('--settle', type=float, default=0.6,
                        help='time after each command step left out of the wrench errors (s)')
    parser.add_argument('--no-fault-duration', type=float, default=60.0)
    parser.add_argument('--faults', nargs='*', default=[k for k, _, _ in FAULTS],
                        help='fault kinds for the table (none: no table)')
    parser.add_argument('--ros', type=float, default=0.0, metavar='SECONDS',
                        help='also run the no-fault test on the node executables')
    parser.add_argument('--detector-supply', choices=('battery', 'nominal'), default='battery',
                        help='ESC thrusters: the detector follows battery_state (default) or '
                             'stays at the nominal supply_voltage (no supply tracking), for '
                             'the fault table')
    args = parser.parse_args(argv)
    cfg = load_config(args.config, 'estimator_node')
    n = len(cfg.thrusters)
    esc = any(t.esc is not None for t in cfg.thrusters)

    t0 = time.perf_counter()
    for supply in (('battery', 'nominal') if esc else ('battery',)):
        nf = no_fault_run(cfg, args.seed, args.no_fault_duration, args.jitter, args.settle,
                          supply)
        volts = nf['loop'].supply_readings
        sag = (f' (battery sagging, battery_state {max(volts):.1f} -> {volts[-1]:.1f} V, '
               f'lowest {min(volts):.1f} V; detector at the '
               f'{"battery_state" if supply == "battery" else "nominal"} supply)'
               if esc else '')
        kinds = ', '.join(f'{k} {c}' for k, c in sorted(nf['alarms'].items()))
        print(f'No faults{sag}: {args.no_fault_duration:g} s, {nf["steps"]} random command '
              f'steps, {nf["readings"]} readings x {n} thrusters: {nf["false_alarms"]} false '
              f'alarms{f" ({kinds})" if kinds else ""}; largest |residual| / band '
              f'{nf["worst_ratio"]:.2f}; wrench error: estimate {fmt(nf["estimate"], 100)} / '
              f'{max(nf["estimate"]) * 100:.1f} %, achieved {fmt(nf["achieved"], 100)} %')
    median, p99 = detector_cost(cfg)
    print(f'FaultDetector.update at {cfg.publish_rate:g} Hz readings: median {median:.0f} us, '
          f'p99 {p99:.0f} us')
    if args.ros > 0.0:
        r = ros_no_fault_run(cfg, args.seed, args.ros, args.config)
        volts = r['battery']
        sag = (f' (battery_state {volts[0]:.1f} -> {volts[-1]:.1f} V, lowest {min(volts):.1f} '
               'V)' if volts else '')
        print(f'No faults, node executables{sag}: {args.ros:g} s, {r["steps"]} random command '
              f'steps: {r["alarms"]} non-ok thruster statuses of {r["statuses"]}, '
              f'{r["reduced_availability"]} availability messages below 1')
        for example in sorted(r.get('examples', ()))[:10]:
            print('   ', example)
    if not args.faults:
        return 0
    print()
    print('| fault | decision | detected | wrong | latency median / max (s) | false alarms '
          '| estimate error median / max | achieved error | achieved, no availability |')
    print('|---|---|---|---|---|---|---|---|---|')
    for kind, value, _ in FAULTS:
        if kind not in args.faults:
            continue
        expected = expected_decision(cfg, kind)
        value = fault_value(cfg, kind, value)
        latencies, wrong, false_alarms, est, ach, ach_off = [], 0, 0, [], [], []
        est_max = 0.0
        trials = 0
        for trial in range(args.trials):
            for index in range(n):
                seed = args.seed * 100003 + trial * 1009 + index * 31 + len(kind)
                r = fault_trial(cfg, seed, index, kind, value, args.jitter, args.settle, True,
                                args.detector_supply)
                # without a capacity change the run without availability is the same run
                off = (fault_trial(cfg, seed, index, kind, value, args.jitter, args.settle,
                                   False, args.detector_supply) if r['reallocated'] else r)
                trials += 1
                if r['latency'] is not None:
                    latencies.append(r['latency'])
                if r['first'] is not None and r['first'] != expected:
                    wrong += 1
                false_alarms += r['false_alarms']
                est += r['estimate']
                est_max = max([est_max] + r['estimate'])
                ach += r['achieved']
                ach_off += off['achieved']
        label = kind if kind in ('stuck', 'hall_dead', 'hall_frozen', 'reversed') else \
            f'{kind} {value:g}'
        lat = (f'{np.median(latencies):.2f} / {np.max(latencies):.2f}' if latencies else '-')
        print(f'| {label} | {DECISION_NAMES[expected]} | {len(latencies)}/{trials} | {wrong} '
              f'| {lat} | {false_alarms} | {fmt(est, 100)} / {est_max * 100:.0f} % '
              f'| {fmt(ach, 100)} % '
              f'| {fmt(ach_off, 100)} % |')
    supply_note = (f', detector at the {args.detector_supply} supply, battery discharged '
                   'over each trial' if esc else '')
    print(f'\n({time.perf_counter() - t0:.0f} s; seed {args.seed}, jitter '
          f'{args.jitter * 1e3:g} ms{supply_note})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
