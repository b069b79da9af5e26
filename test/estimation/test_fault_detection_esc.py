"""FaultDetector on ESC thrusters (BlueROV2 Heavy) while the battery sags (no ROS): the
expected speed follows the supply it is given, so a healthy thruster raises no alarm from a
full to an empty battery, and a stuck or degraded one is still found."""

import numpy as np
import pytest

from sauvim_thrusters.plant.battery import Battery
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.estimation.fault_detection import DEGRADED, FAILED, OK, FaultDetector
from sauvim_thrusters.plant.simulation import Fault, ThrusterSimulation
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import ROOT

READING_PERIOD = 0.01  # s, the driver's publish rate
COMMAND_PERIOD = 0.02  # s
BATTERY_PERIOD = 0.1  # s, battery_state at the config's battery.publish_rate
DURATION = 8.0  # s: the battery's open-circuit voltage runs from 16.8 V to 13 V over it


@pytest.fixture(scope='module')
def cfg():
    return load_config(str(ROOT / 'config' / 'bluerov2_heavy.yaml'), 'estimator_node')


class SagRig:
    """ESC plants on the config's battery, discharged from full to empty over DURATION;
    random thrust steps converted at the present supply (as the allocator's compensation
    does); the detector given the battery voltage at BATTERY_PERIOD unless ``nominal``."""

    def __init__(self, cfg, seed=0, nominal=False):
        self.battery = Battery(cfg.battery)
        self.sim = ThrusterSimulation(cfg.require_plants(), 1.0 / cfg.simulation_rate,
                                      cfg.speed_window, seed=seed, battery=self.battery)
        self.models = ThrusterModels.from_config(cfg)
        self.detector = FaultDetector(cfg)
        self.nominal = nominal
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.thrust = np.zeros(len(cfg.thrusters))
        self.log = []  # (t, decisions)
        self.supplies = []

    def run(self, until, on_reading=None):
        per_command = round(COMMAND_PERIOD / READING_PERIOD)
        per_battery = round(BATTERY_PERIOD / READING_PERIOD)
        while self.t < until - 1e-9:
            k = round(self.t / READING_PERIOD)
            if k % per_battery == 0:
                self.battery.charge_used = min(self.t / DURATION, 1.0) * self.battery.capacity
                voltage = self.battery.voltage()
                self.supplies.append(voltage)
                self.models.set_supply_voltage(voltage)
                if not self.nominal:
                    self.detector.set_supply(voltage)
            if k % 100 == 0:  # a new random step every second, within the present limits
                reverse, forward = self.models.thrust_limits()
                self.thrust = self.rng.uniform(-0.7 * reverse, 0.7 * forward)
            if k % per_command == 0:
                voltage = self.models.thrust_to_voltage(self.thrust)
                self.sim.set_voltage(voltage)
                self.detector.command(self.t + self.rng.uniform(-0.005, 0.005), voltage)
            self.t = round(self.t + READING_PERIOD, 9)
            self.sim.advance_to(self.t)
            self.detector.update(self.t, self.sim.measured_speed)
            self.log.append((self.t, self.detector.decision.copy()))
            if on_reading is not None:
                on_reading(self)

    def first(self, index, decision, since):
        return next((t - since for t, d in self.log if t > since and d[index] == decision),
                    None)


def test_healthy_esc_thrusters_raise_no_alarm_across_the_sag(cfg):
    rig = SagRig(cfg, seed=2)
    efficiency = []
    rig.run(DURATION, lambda r: efficiency.append(r.detector.efficiency.copy()))
    assert max(rig.supplies) > 16.0 and rig.supplies[-1] < 13.0  # OCV 13 V, less the load
    assert all(np.all(d == OK) for _, d in rig.log)
    assert np.all(rig.detector.capacity == 1.0)
    assert rig.detector.supply_updates > 20
    np.testing.assert_allclose(rig.detector.supply[0], rig.supplies[-1], atol=0.02)
    late = np.array(efficiency[len(efficiency) // 2:])
    assert late.min() > 0.85  # the efficiency estimate stays near 1 to the end
    # The same run judged at the nominal 16 V: the sag looks like degraded thrusters.
    nominal = SagRig(cfg, seed=2, nominal=True)
    nominal.run(DURATION)
    assert any(np.any(d != OK) for _, d in nominal.log)


@pytest.mark.parametrize('kind, value, expected, within', [
    ('stuck', 1.0, FAILED, 0.5), ('efficiency', 0.5, DEGRADED, 3.0)])
def test_stuck_and_degraded_esc_thrusters_are_found_during_the_sag(cfg, kind, value,
                                                                   expected, within):
    rig = SagRig(cfg, seed=5)
    index = 4  # vertical_front_port
    rig.run(4.0)
    t_fault = rig.t
    rig.sim.set_fault(index, Fault(kind, value))
    rig.run(DURATION)
    latency = rig.first(index, expected, t_fault)
    assert latency is not None and latency < within, (kind, latency)
    assert rig.detector.decision[index] == expected
    others = np.arange(8) != index
    assert all(np.all(d[others] == OK) for _, d in rig.log)
    assert rig.supplies[-1] < 13.0


def test_the_expected_steady_speed_is_the_esc_models_at_the_present_supply(cfg):
    detector = FaultDetector(cfg)
    curve = detector.models.esc_curves[0]
    knot = list(curve.input_knots).index(5.0)
    t = 0.0
    for supply in (13.0, None, 14.5):
        w = curve.speeds_at(16.0 if supply is None else supply)[knot]
        assert detector.set_supply(supply)  # each a move of 0.02 V or more: re-derived
        for _ in range(150):  # 1.5 s of steady commands and readings at that speed
            detector.command(t, np.full(8, 5.0))
            t = round(t + READING_PERIOD, 9)
            detector.update(t, np.full(8, w))
        np.testing.assert_allclose(detector.expected, w, rtol=1e-3)
        assert np.all(detector.decision == OK)
    assert not detector.set_supply(14.51)  # within the 0.02 V resolution: nothing re-derived
    assert detector.supply[0] == 14.5
