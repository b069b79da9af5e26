"""The shipped BlueROV2-like configs: valid, self-consistent, and running the whole pipeline."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped

from sauvim_thrusters.allocation.allocator import make_allocator
from sauvim_thrusters.vehicle.config import ConfigError, load_config
from sauvim_thrusters.plant.esc_plant import EscPlants
from sauvim_thrusters.vehicle.geometry import AXES
from sauvim_thrusters.plant.simulation import ThrusterSimulation
from sauvim_thrusters.models.thruster_model import ThrusterModels
from support import HEAVY, ROOT, Pipeline, esc_supply, wait_until, wrench_values

BLUEROV2 = ROOT / 'config' / 'bluerov2.yaml'
# A feasible wrench per vehicle on its controlled axes (bluerov2 does not control pitch).
COMMANDS = {
    HEAVY: [40.0, -20.0, 30.0, 2.0, -3.0, 5.0],
    BLUEROV2: [40.0, -20.0, 30.0, 2.0, 0.0, 5.0],
}


@pytest.mark.parametrize('path, n, axes, nullity', [
    (HEAVY, 8, AXES, 2),
    (BLUEROV2, 6, ('surge', 'sway', 'heave', 'roll', 'yaw'), 1),
])
def test_configs_validate_with_the_expected_layout(path, n, axes, nullity):
    cfg = load_config(str(path))
    assert len(cfg.thrusters) == n
    assert cfg.controlled_axes == axes
    assert cfg.geometry.nullspace_basis.shape == (n, nullity)
    horizontal = [t for t in cfg.thrusters if t.direction[2] == 0.0]
    assert len(horizontal) == 4
    for t in horizontal:  # vectored: thrust axes at 45 degrees to x
        assert abs(t.direction[0]) == pytest.approx(abs(t.direction[1]))


def test_bluerov2_cannot_control_pitch_and_validation_says_so():
    cfg = load_config(str(BLUEROV2))
    with pytest.raises(ConfigError, match=r'uncontrollable direction\(s\): .*pitch'):
        cfg.with_values({'controlled_axes': list(AXES)})
    for axis in ('sway', 'heave', 'roll', 'yaw'):  # keeping pitch, dropping another fails too
        with pytest.raises(ConfigError):
            cfg.with_values({'controlled_axes': [a for a in AXES if a != axis]})
    # the only pitch moment is the surge thrusters' 0.085 m lever below the centre of mass
    a = cfg.geometry.full
    np.testing.assert_allclose(a[AXES.index('pitch')], -0.085 * a[AXES.index('surge')],
                               atol=1e-12)


@pytest.mark.parametrize('path', [HEAVY, BLUEROV2])
def test_esc_plant_agrees_with_the_esc_model(path):
    """Both identified from the same T200 tables: the plant's steady thrust at the model's
    supply is the model's within the identification errors (3 % of max thrust)."""
    cfg = load_config(str(path))
    models = ThrusterModels.from_config(cfg)
    u = np.linspace(-10.0, 10.0, 81)
    for j, t in enumerate(cfg.thrusters):
        assert t.plant.kind == 'esc' and t.model == 'esc'
        plant = EscPlants((t.plant,) * len(u))
        _, thrust, _ = plant.steady_state(u, t.esc.supply_voltage)
        voltages = np.zeros((len(u), len(cfg.thrusters)))
        voltages[:, j] = u
        model = np.array([models.voltage_to_thrust(v)[j] for v in voltages])
        scale = max(t.max_forward_thrust, t.max_reverse_thrust)
        assert np.max(np.abs(thrust - model)) <= 0.03 * scale, t.name


@pytest.mark.parametrize('path', [HEAVY, BLUEROV2])
def test_simulated_plant_settles_on_the_commanded_thrust(path):
    cfg = load_config(str(path))
    models = ThrusterModels.from_config(cfg)
    n = len(cfg.thrusters)
    fraction = np.linspace(-0.9, 0.9, n)
    thrust = fraction * np.where(fraction < 0.0, models.max_reverse_thrust,
                                 models.max_forward_thrust)
    supply = esc_supply(cfg).get('battery.fixed_voltage')
    sim = ThrusterSimulation(cfg.require_plants(), step=1.0 / cfg.simulation_rate,
                             speed_window=cfg.speed_window, seed=cfg.seed,
                             supply_voltage=supply)
    sim.set_voltage(models.thrust_to_voltage(thrust))
    sim.step(int(3.0 / sim.dt))
    # the model and the plant are two fits of the same tables (3 % of max thrust)
    np.testing.assert_allclose(sim.thrust, thrust, rtol=0.0, atol=0.03 * 50.0)


def quantisation_bound(cfg, thrust: np.ndarray) -> np.ndarray:
    """Largest wrench error (6,) from one Hall edge of speed error on every thruster."""
    models = ThrusterModels.from_config(cfg)
    plants = cfg.require_plants()
    # a Hall edge in the window, or the ESC telemetry's eRPM quantum
    dq = np.array([p.erpm_resolution / p.pole_pairs * (2.0 * np.pi / 60.0) if p.kind == 'esc'
                   else 2.0 * np.pi / (p.hall_pulses_per_rev * p.gear_ratio * cfg.speed_window)
                   for p in plants])
    w = np.abs(models.speed_from_thrust(thrust))
    k = np.where(thrust >= 0.0, models.forward_thrust_coeff, models.reverse_thrust_coeff)
    return np.abs(cfg.geometry.full) @ (k * (2.0 * w * dq + dq * dq))


@pytest.mark.parametrize('path', [HEAVY, BLUEROV2], ids=['bluerov2_heavy', 'bluerov2'])
def test_feasible_wrench_comes_back_in_the_estimate(ros, probe, path):
    cfg = load_config(str(path))
    command = np.array(COMMANDS[path])
    expected = make_allocator(cfg).allocate(command)
    assert not expected.saturated
    controlled = [AXES.index(a) for a in cfg.controlled_axes]
    np.testing.assert_allclose(expected.achieved[controlled], command[controlled], atol=1e-9)
    with Pipeline(params_file=path, params=esc_supply(cfg)) as pipeline:
        probe.subscribe(WrenchStamped, 'estimated_wrench')
        probe.subscribe(WrenchStamped, 'allocation/achieved_wrench')
        assert wait_until(lambda: probe.node.count_subscribers('cmd_wrench') > 0
                          and probe.last('estimated_wrench') is not None, 20)
        probe.command(command, duration=2.5)  # settling
        t_settled = time.monotonic()
        probe.command(command, duration=1.0)
        estimates = np.array([wrench_values(m)
                              for m in probe.since('estimated_wrench', t_settled)])
        achieved = np.array(wrench_values(probe.last('allocation/achieved_wrench')))
        for name, process in pipeline.processes.items():
            assert process.proc.poll() is None, process.output()
    assert len(estimates) >= 20
    # the allocator's achieved wrench is A T over all six axes (bluerov2: pitch follows surge)
    np.testing.assert_allclose(achieved, expected.achieved, atol=1e-6)
    # What the vehicle really does: the plant's steady thrust at the inputs the model chose.
    # The ESC model and the ESC plant are two fits of the same bench tables, so they differ
    # by up to 3 % of max thrust per thruster (test_esc_plant_agrees_with_the_esc_model);
    # the estimate must find the plant's wrench, which is that close to the command.
    models = ThrusterModels.from_config(cfg)
    supply = esc_supply(cfg)['battery.fixed_voltage']
    _, plant_thrust, _ = EscPlants(cfg.require_plants()).steady_state(
        models.thrust_to_voltage(expected.thrust), supply)
    truth = cfg.geometry.full @ plant_thrust
    mismatch = np.abs(cfg.geometry.full) @ np.full(len(cfg.thrusters), 0.03 * 52.0)
    assert np.all(np.abs(truth - expected.achieved) <= mismatch)
    tolerance = quantisation_bound(cfg, expected.thrust) + 0.01 * np.abs(truth) + 0.05
    for est in estimates:
        assert np.all(np.abs(est - truth) <= tolerance), (est, truth, tolerance)
    assert np.all(np.abs(estimates.mean(axis=0)[controlled] - truth[controlled])
                  <= 0.5 * tolerance[controlled])
