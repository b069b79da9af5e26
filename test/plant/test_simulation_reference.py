"""The amplifier simulation step without numba gives bitwise the numba kernel's results.

test/data/simulation_numba_reference.npz was written by the numba kernel (commit 677c891)
for this scenario on config/sauvim.yaml: random commands (with a NaN), every fault kind, the
brake, and step counts from 1 to 199 between them.
"""

import numpy as np

from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.plant.simulation import FAULT_KINDS, Fault, ThrusterSimulation
from support import ROOT


def scenario(sim: ThrusterSimulation) -> np.ndarray:
    rng = np.random.default_rng(1)
    rows = []
    for k in range(60):
        v = rng.uniform(-10, 10, sim.n)
        v[rng.random(sim.n) < 0.2] = 0.0
        if k == 5:
            v[0] = np.nan
        sim.set_voltage(v)
        if k % 10 == 3:
            kind = FAULT_KINDS[(k // 10) % len(FAULT_KINDS)]
            sim.set_fault(k // 10 % sim.n, Fault(kind, 0.5 if kind in (
                'efficiency', 'current_limit') else 1.0))
        sim.set_brake(k % 17 == 16)
        sim.step(int(rng.integers(1, 200)))
        rows.append(np.concatenate([sim.speed, sim.angle, sim.current, sim.measured_speed,
                                    sim.thrust, sim.voltage_cmd]))
    return np.array(rows)


def test_amplifier_step_is_bitwise_the_numba_kernel():
    cfg = load_config(str(ROOT / 'config' / 'sauvim.yaml'), 'thruster_driver_node')
    sim = ThrusterSimulation(cfg.require_plants(), step=1e-3, speed_window=0.05, seed=7)
    reference = np.load(ROOT / 'test' / 'data' / 'simulation_numba_reference.npz')['sauvim']
    np.testing.assert_array_equal(scenario(sim), reference)
