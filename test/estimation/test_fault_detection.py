"""FaultDetector driven directly by the thruster simulation (no ROS): fast and deterministic."""

import numpy as np
import pytest

from sauvim_thrusters.vehicle.config import ConfigError, load_config
from sauvim_thrusters.vehicle.param_schema import thruster_param
from sauvim_thrusters.estimation.fault_detection import (DEGRADED, FAILED, OK, REVERSED,
                                                         SENSOR_FAULT, FaultDetector)
from sauvim_thrusters.plant.simulation import Fault, ThrusterSimulation
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import CONFIG

READING_PERIOD = 0.01  # s, the driver's publish rate
COMMAND_PERIOD = 0.02  # s


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(CONFIG), 'estimator_node')


class Rig:
    """Simulated thrusters feeding a detector: commands with arrival jitter, Hall readings."""

    def __init__(self, cfg, seed=0, jitter=0.005):
        self.cfg = cfg
        self.models = ThrusterModels.from_config(cfg)
        self.sim = ThrusterSimulation(cfg.require_plants(), 1.0 / cfg.simulation_rate,
                                      cfg.speed_window, seed=seed)
        self.detector = FaultDetector(cfg)
        self.rng = np.random.default_rng(seed)
        self.jitter = jitter
        self.t = 0.0
        self.thrust = np.zeros(len(cfg.thrusters))
        self.log = []  # (t, decisions, detector thrust, true thrust)

    def run(self, duration, every_reading=None):
        steps = int(round(duration / READING_PERIOD))
        per_command = int(round(COMMAND_PERIOD / READING_PERIOD))
        for k in range(steps):
            if k % per_command == 0:
                voltage = self.models.thrust_to_voltage(self.thrust)
                self.sim.set_voltage(voltage)
                self.detector.command(self.t + self.rng.uniform(-self.jitter, self.jitter),
                                      voltage)
            self.t = round(self.t + READING_PERIOD, 9)
            self.sim.advance_to(self.t)
            self.detector.update(self.t, self.sim.measured_speed)
            self.log.append((self.t, self.detector.decision.copy(),
                             self.detector.thrust.copy(), self.sim.thrust.copy()))
            if every_reading is not None:
                every_reading(self)

    def fault(self, index, kind, value=1.0):
        self.sim.set_fault(index, Fault(kind, value))
        return self.t

    def first(self, index, decision, since):
        """Time after ``since`` at which thruster ``index`` first had ``decision``."""
        for t, decisions, _, _ in self.log:
            if t > since and decisions[index] == decision:
                return t - since
        return None

    def decisions_since(self, index, since):
        return {int(d[index]) for t, d, _, _ in self.log if t > since}


def random_thrusts(cfg, rng, fraction=0.6):
    lo = -cfg.column('max_reverse_thrust') * fraction
    hi = cfg.column('max_forward_thrust') * fraction
    return rng.uniform(lo, hi) * (rng.random(len(lo)) < 0.8)


HEAVE = 4  # heave_bow_port
STEADY = np.array([120.0, -40.0, 30.0, -20.0, 50.0, 40.0, -25.0, 60.0])  # N


def test_random_command_steps_raise_no_alarm(cfg):
    rig = Rig(cfg, seed=3)
    worst = []
    rig_rng = np.random.default_rng(11)
    for _ in range(12):
        rig.thrust = random_thrusts(cfg, rig_rng)
        rig.run(rig_rng.uniform(0.3, 2.0),
                lambda r: worst.append(np.max(np.abs(r.detector.residual) / r.detector.band)))
    assert rig.t > 10.0
    assert all(np.all(d == OK) for _, d, _, _ in rig.log)
    assert np.all(rig.detector.capacity == 1.0)
    # the expected-response model follows the real rotors through every step
    assert max(worst) < 0.6
    np.testing.assert_allclose(rig.detector.efficiency, 1.0, atol=0.03)


def test_full_range_steps_and_reversals_are_not_faults(cfg):
    rig = Rig(cfg, seed=4)
    top = cfg.column('max_forward_thrust')
    bottom = -cfg.column('max_reverse_thrust')
    for thrust in (top, bottom, np.zeros(8), top, 0.1 * top, bottom):
        rig.thrust = thrust
        rig.run(0.7)
    assert all(np.all(d == OK) for _, d, _, _ in rig.log)


def test_stuck_thruster_fails_within_a_third_of_a_second(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'stuck')
    rig.run(1.0)
    latency = rig.first(HEAVE, FAILED, t_fault)
    assert latency is not None and latency <= 0.3, latency
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, FAILED}
    assert rig.detector.capacity[HEAVE] == 0.0
    others = np.arange(8) != HEAVE
    assert np.all(rig.detector.decision[others] == OK)
    level, message, values = rig.detector.describe(HEAVE)
    assert level == 2 and 'no shaft speed' in message and values['decision'] == 'failed'


def test_efficiency_loss_is_degraded_with_its_estimate(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'efficiency', 0.5)
    rig.run(4.0)
    assert rig.first(HEAVE, DEGRADED, t_fault) is not None
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, DEGRADED}
    assert rig.detector.decision[HEAVE] == DEGRADED
    assert abs(rig.detector.efficiency[HEAVE] - 0.5) <= 0.1
    assert rig.detector.capacity[HEAVE] == pytest.approx(rig.detector.efficiency[HEAVE],
                                                         abs=0.01)
    # the speed-based thrust stays right: T = k w|w| holds for a fouled propeller
    _, _, estimate, true = rig.log[-1]
    assert abs(estimate[HEAVE] - true[HEAVE]) < 1.0


def test_dead_hall_sensor_is_a_sensor_fault_and_the_estimate_does_not_jump(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'hall_dead')
    rig.run(1.5)
    assert rig.first(HEAVE, SENSOR_FAULT, t_fault) <= 0.2
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, SENSOR_FAULT}
    assert rig.detector.capacity[HEAVE] == 1.0  # the thruster still pushes
    tcm = cfg.geometry.full
    errors = [np.linalg.norm(tcm @ (est - true)) for t, _, est, true in rig.log
              if t > t_fault - 0.5]
    assert max(errors) < 2.0  # N and N m: no jump at the fault, none after it
    assert 'dead sensor' in rig.detector.describe(HEAVE)[1]


def test_frozen_hall_sensor_shows_when_the_command_moves(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'hall_frozen')
    rig.run(1.0)  # steady command: the frozen reading is still the right one
    assert rig.detector.decision[HEAVE] == OK
    t_move = rig.t
    rig.thrust = STEADY * np.where(np.arange(8) == HEAVE, 0.3, 1.0)
    rig.run(1.0)
    assert rig.first(HEAVE, SENSOR_FAULT, t_move) <= 0.4
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, SENSOR_FAULT}
    _, _, estimate, true = rig.log[-1]
    assert abs(estimate[HEAVE] - true[HEAVE]) < 1.0  # the command's thrust stands in


def test_reversed_wiring_is_reversed(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'reversed')
    rig.run(1.0)
    assert rig.first(HEAVE, REVERSED, t_fault) <= 0.5
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, REVERSED}
    assert rig.detector.capacity[HEAVE] == 0.0


def test_current_limit_shows_as_degraded_when_commanded_beyond_it(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY * np.where(np.arange(8) == HEAVE, 1.6, 1.0)  # 80 N
    rig.run(2.0)
    t_fault = rig.fault(HEAVE, 'current_limit', 0.3)  # about 28 N at most
    rig.run(3.0)
    assert rig.detector.decision[HEAVE] == DEGRADED
    assert rig.decisions_since(HEAVE, t_fault) <= {OK, DEGRADED}


def test_sensor_comes_back_and_is_reinstated_only_after_recovery_time(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    rig.fault(HEAVE, 'hall_dead')
    rig.run(1.0)
    assert rig.detector.decision[HEAVE] == SENSOR_FAULT
    t_back = rig.fault(HEAVE, 'none')
    rig.run(4.0)
    reinstated = rig.first(HEAVE, OK, t_back)
    recovery = cfg.detector.recovery_time
    assert reinstated is not None and recovery <= reinstated <= recovery + 0.5


def test_degraded_hysteresis_and_recovery(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    rig.fault(HEAVE, 'efficiency', 0.5)
    rig.run(3.0)
    assert rig.detector.decision[HEAVE] == DEGRADED
    # between degraded_efficiency (0.8) and recovered_efficiency (0.9): stays degraded
    t_partial = rig.fault(HEAVE, 'efficiency', 0.85)
    rig.run(5.0)
    assert rig.decisions_since(HEAVE, t_partial) == {DEGRADED}
    assert abs(rig.detector.efficiency[HEAVE] - 0.85) <= 0.05
    t_clean = rig.fault(HEAVE, 'none')
    rig.run(5.0)
    reinstated = rig.first(HEAVE, OK, t_clean)
    assert reinstated is not None and reinstated >= cfg.detector.recovery_time
    assert rig.detector.capacity[HEAVE] == 1.0


def test_a_failed_thruster_nobody_commands_stays_failed(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(2.0)
    rig.fault(HEAVE, 'stuck')
    rig.run(0.5)
    assert rig.detector.decision[HEAVE] == FAILED
    rig.fault(HEAVE, 'none')  # freed, but the allocator no longer uses it
    rig.thrust = np.where(np.arange(8) == HEAVE, 0.0, STEADY)
    rig.run(5.0)
    assert rig.detector.decision[HEAVE] == FAILED
    rig.thrust = STEADY  # commanded again, it behaves: reinstated after recovery_time
    t_used = rig.t
    rig.run(4.0)
    assert rig.first(HEAVE, OK, t_used) >= cfg.detector.recovery_time


def test_a_sensor_dead_at_rest_is_taken_as_a_failed_thruster(cfg):
    """At rest a dead Hall sensor and a dead rotor read the same: the safe verdict wins."""
    rig = Rig(cfg)
    rig.thrust = np.where(np.arange(8) == HEAVE, 0.0, STEADY)
    rig.run(1.0)
    rig.fault(HEAVE, 'hall_dead')
    rig.run(0.5)
    rig.thrust = STEADY
    t_cmd = rig.t
    rig.run(1.0)
    # after command_lag: a late driver could not have started it yet
    assert rig.first(HEAVE, FAILED, t_cmd) <= cfg.detector.command_lag + 0.3


def test_reconfigure_keeps_the_decisions(cfg):
    rig = Rig(cfg)
    rig.thrust = STEADY
    rig.run(1.0)
    rig.fault(HEAVE, 'stuck')
    rig.run(0.5)
    rig.detector.reconfigure(cfg.with_values({'estimator.speed_noise': 3.0}))
    assert rig.detector.decision[HEAVE] == FAILED and rig.detector.speed_noise == 3.0
    rig.run(0.5)
    assert rig.detector.decision[HEAVE] == FAILED


def test_detector_parameters_are_validated(cfg):
    with pytest.raises(ConfigError, match='estimator.degraded_efficiency'):
        cfg.with_values({'estimator.degraded_efficiency': 0.95})
    with pytest.raises(ConfigError, match='estimator.detection_time'):
        cfg.with_values({'estimator.detection_time': -1.0})
    name = cfg.names[0]
    with pytest.raises(ConfigError, match=thruster_param(name, 'time_constant')):
        cfg.with_values({thruster_param(name, 'time_constant'): 0.0})
    params = cfg.to_parameters()
    assert params['estimator.recovery_time'] == cfg.detector.recovery_time
    assert params[thruster_param(name, 'time_constant')] == cfg.thrusters[0].time_constant


def test_time_constants_are_those_of_the_simulated_rotors(cfg):
    for t in cfg.thrusters:
        p = t.plant
        w_max = np.sqrt(t.max_forward_thrust / t.forward_thrust_coeff)
        assert t.time_constant == pytest.approx(
            p.rotor_inertia / (2.0 * p.forward_torque_coeff * w_max), rel=1e-3)


def test_the_response_model_steps_a_rotor_up_and_stops_it_at_zero():
    from sauvim_thrusters.models.response_model import MODEL_STEP, drive_state, model_steps
    ones = [1.0, 1.0]  # the thrusters' coefficients, as lists
    drive, commanded, start, push_fwd, push_rev = drive_state(
        np.array([5.0, 0.5]), [0.0, 0.0], ones, ones, [10.0, 10.0], [None, None])
    assert drive == [5.0, 0.5] and commanded == [True, False]
    assert start[0] == pytest.approx(MODEL_STEP * 10.0 * 4.0) and start[1] == 0.0
    assert push_fwd == [40.0, -5.0] and push_rev == [60.0, 15.0]  # b (v -+ v_dz)
    rings = [np.zeros((4, 2)) for _ in range(3)]
    speed, angle = model_steps(6, MODEL_STEP, 0, np.zeros(2), np.zeros(2), start, push_fwd,
                               push_rev, [1e-3, 1e-3], [1e-3, 1e-3], [0.0, 0.0],
                               np.array([7.0, 0.0]), *rings)
    assert speed[0] > start[0] > 0.0 and speed[1] == 0.0 and angle[0] > 0.0
    # the ring keeps the last 4 of the 6 steps, the newest in slot 6 % 4
    assert rings[1][6 % 4, 0] == speed[0] and rings[2][:, 0].tolist() == [7.0] * 4
    # a rotor that would cross zero against its drive stops there
    stopped, _ = model_steps(1, 1.0, 0, np.array([1.0, -1.0]), np.zeros(2), [0.0, 0.0],
                             [-100.0, -100.0], [100.0, 100.0], ones, ones, [0.0, 0.0],
                             np.zeros(2), *rings)
    assert stopped.tolist() == [0.0, 0.0]
