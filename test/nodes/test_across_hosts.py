"""Deployment tests: the allocator on one host, the driver and estimator on another.

The hosts are network namespaces joined by a veth pair (test/netns.py), with SUBNET
discovery, so every command crosses a real link that the test can cut, restore and
make lossy. Needs root and iproute2 (as in CI); skipped otherwise, with the reason.

After a cut the driver ramps its amplifiers to 0 V and brakes: the true thrust of
every thruster is zero within command_timeout + ramp time + 0.2 s, the estimate a
Hall window later.
"""

import time

import numpy as np
import pytest

from netns import (Deployment, HostPair, impairment_unavailable,
                   measure_lossy_link, ramp_time, unavailable_reason)
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG

CFG = load_config(str(CONFIG))
WRENCH = [100.0, 0.0, 0.0, 0.0, 0.0, 20.0]
MARGIN = 0.2  # s on top of command_timeout + ramp time
RESUME_WITHIN = 2.0  # s after the link is back


@pytest.fixture(scope='module')
def namespaces():
    reason = unavailable_reason()
    if reason:
        pytest.skip(f'deployment tests need network namespaces: {reason}')


@pytest.fixture(scope='module')
def hosts(namespaces):
    pair = HostPair()
    yield pair
    pair.close()


@pytest.fixture(scope='module')
def deployment(hosts):
    d = Deployment(hosts)
    yield d
    d.close()


def follows(cmd_thrust):
    """Whether a true-thrust record is the commanded thrust (to 5 % + 1 N per thruster)."""
    cmd = np.asarray(cmd_thrust)
    return lambda m: bool(np.all(np.abs(np.array(m['effort']) - cmd) <= 0.05 * np.abs(cmd) + 1.0))


def driver_status(deployment, since: float) -> dict:
    found = deployment.driver_status(since)
    assert found is not None, 'no driver diagnostics:\n' + deployment.outputs()
    return found[1]


def stamped_after(wall_time: float, predicate):
    return lambda m: m['stamp'] >= wall_time and predicate(m)


def all_zero(field):
    return lambda m: not any(m[field])


def test_lossy_link_drives_the_thrusters_without_watchdog_trips(namespaces):
    # A shorter run of benchmarks/lossy_link.py (20 s there), on its own pair of hosts.
    reason = impairment_unavailable()
    if reason:
        pytest.skip(f'no way to make a lossy link: {reason}')
    result = measure_lossy_link(WRENCH, duration=5.0, loss=0.2, delay=0.02, rate=100.0)
    print(f'lossy link: {result}')
    assert all(result['nodes_alive'].values()), result
    assert result['watchdog_trips'] == 0, result
    assert result['watchdog_status_not_ok'] == 0, result
    assert result['estimate_error_max'] <= 0.05, result
    assert result['driver_command_rate_hz'] >= 50.0, result


@pytest.fixture
def link(deployment, hosts):
    """The module's hosts; afterwards the link is up and the commander quiet, whatever
    the test did."""
    yield hosts
    hosts.restore()
    deployment.commander.stop('cmd_wrench')


@pytest.mark.parametrize('stamp_offset', [0.0, 3600.0],
                         ids=['stamped_now', 'stamped_an_hour_ahead'])
def test_cut_link_stops_the_thrusters_and_restore_resumes(deployment, link, stamp_offset):
    # Times of the driver's outputs are their stamps (the driver's clock, this machine's
    # wall clock), so a busy recorder does not add its own delays to the driver's.
    rec, cmdr = deployment.recorder, deployment.commander
    assert deployment.wait_ready(), deployment.outputs()
    t0 = time.monotonic()
    deployment.command(WRENCH, 100.0, stamp_offset)
    assert deployment.wait_connected(), deployment.outputs()
    cmd = cmdr.wait_for('thrusters/cmd_thrust', lambda m: any(m['effort']), 10, t0)
    assert cmd is not None, 'the allocator published no thrusts'
    cmd_thrust = cmd[1]['effort']

    # Thrusts follow the command across the link, and so does the estimate.
    following = rec.wait_for('thrusters/true_thrust', follows(cmd_thrust), 15, t0)
    assert following is not None, rec.last('thrusters/true_thrust')
    time.sleep(0.5)
    steady = rec.since('thrusters/true_thrust', following[0])
    assert len(steady) >= 20 and all(follows(cmd_thrust)(m) for _, m in steady)
    tolerance = 0.03 * np.linalg.norm(WRENCH) + 2.0
    estimate = rec.wait_for('estimated_wrench', lambda m: np.all(
        np.abs(np.array(m['wrench']) - WRENCH) <= tolerance), 10, following[0])
    assert estimate is not None, (rec.last('estimated_wrench'), deployment.outputs())
    commanded = rec.wait_for('thrusters/cmd_voltage', lambda m: any(m['effort']), 10,
                             following[0])
    assert commanded is not None, 'the recorder on b hears no voltage commands'
    voltage = np.array(commanded[1]['effort'])
    before = driver_status(deployment, time.monotonic())

    # Cut: the driver ramps its amplifiers to zero and brakes, the estimate follows.
    cut_at, cut_mono = time.time(), time.monotonic()
    link.cut()
    cut_done = time.time()
    ramp = ramp_time(CFG, voltage)
    zero = {name: rec.wait_for(topic, stamped_after(cut_at, all_zero(field)), 10)
            for name, topic, field in (('current', 'thrusters/motor_current', 'effort'),
                                       ('thrust', 'thrusters/true_thrust', 'effort'),
                                       ('estimate', 'estimated_wrench', 'wrench'))}
    assert all(zero.values()), {k: v is not None for k, v in zero.items()}
    took = {name: z[1]['stamp'] - cut_at for name, z in zero.items()}
    print(f'after the cut ({stamp_offset:+g} s stamps): {took}, ramp {ramp:.3f} s')
    timeout = CFG.command_timeout
    assert took['current'] <= timeout + ramp + MARGIN, took
    assert took['thrust'] <= timeout + ramp + MARGIN, took
    assert took['estimate'] <= timeout + ramp + CFG.speed_window + MARGIN, took
    status = driver_status(deployment, zero['current'][0])
    assert status['level'] == 1 and 'no fresh voltage command' in status['message'], status
    assert int(status['values']['watchdog_trips']) == int(before['values']['watchdog_trips']) + 1
    time.sleep(0.5)
    crossed = [m for _, m in rec.since('thrusters/cmd_voltage', cut_mono)
               if m['stamp'] - stamp_offset > cut_done]
    assert not crossed, f'{len(crossed)} commands sent after the cut reached the driver'

    # Restore: the same processes follow the command again.
    restore_at, restore_mono = time.time(), time.monotonic()
    link.restore()
    back = rec.wait_for('thrusters/true_thrust', stamped_after(restore_at, follows(cmd_thrust)),
                        10)
    assert back is not None, rec.last('thrusters/true_thrust')
    first = rec.since('thrusters/cmd_voltage', restore_mono)[0][0] - restore_mono
    print(f'after the restore: commands arrive after {first:.3f} s, '
          f'thrusts follow after {back[1]["stamp"] - restore_at:.3f} s')
    assert back[1]['stamp'] - restore_at <= RESUME_WITHIN
    status = driver_status(deployment, back[0])
    assert status['level'] == 0 and status['message'] == 'running', status
    assert all(deployment.alive().values()), deployment.alive()
