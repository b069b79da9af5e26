"""The bridge's MAVLink side (ardusub.bridge, no ROS) against the ArduSub 4.5 peer on loopback:
output functions, overrides, the interlock, heartbeats, link loss, reboot, telemetry,
signing, and bad input on the link."""

import math
import os
import random
import threading
import time

import pytest

from ardusub_peer import ArduSubPeer, free_udp_port
from sauvim_thrusters.ardusub.bridge import ArduSubBridge, Listener
from sauvim_thrusters.ardusub.settings import read_settings
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.vehicle.params_file import read_params_file
from support import ROOT, wait_until

HEAVY_ARDUSUB = str(ROOT / 'config' / 'bluerov2_heavy_ardusub.yaml')
PARAMS = read_params_file(HEAVY_ARDUSUB, 'ardusub_bridge')
CONFIG = load_config(HEAVY_ARDUSUB, 'ardusub_bridge')
NAMES = list(CONFIG.names)
CHANNELS = {n: PARAMS[f'thrusters.{n}.channel'] for n in NAMES}
NEUTRAL = (1500,) * 8
KEY = bytes(range(32))


class Recorder(Listener):
    def __init__(self):
        super().__init__()
        self.batteries, self.output_msgs, self.speed_msgs, self.log = [], [], [], []
        self.battery = self.batteries.append
        self.outputs = self.output_msgs.append
        self.speeds = self.speed_msgs.append
        self.info = self.warning = self.error = self.log.append


class Rig:
    def __init__(self, tmp_path, peer_key=None, **changes):
        port = free_udp_port()
        key_file = ''
        if 'key' in changes:
            key_file = str(tmp_path / 'key')
            with open(key_file, 'w') as f:
                f.write(changes.pop('key').hex())
        peer_kwargs = {k: changes.pop(k) for k in ('armed', 'fs_gcs_enable', 'esc_telemetry')
                       if k in changes}
        self.peer = ArduSubPeer(port, signing_key=peer_key, **peer_kwargs)
        params = {**PARAMS, 'ardusub.url': f'udpin:127.0.0.1:{port}',
                  'ardusub.restore_dir': str(tmp_path), 'ardusub.signing_key_file': key_file,
                  **changes}
        self.settings = read_settings(params, CONFIG)
        self.listener = Recorder()
        self.bridge = ArduSubBridge(self.settings, NAMES, self.listener)
        self.bridge.start()
        self._commanding = None

    def command(self, pulses):
        """Send this cmd_pwm (per thruster, us) at 50 Hz until the next call (None: stop)."""
        if self._commanding is not None:
            self._commanding.set()
        if pulses is None:
            self._commanding = None
            return
        done = self._commanding = threading.Event()

        def run():
            while not done.is_set():
                self.bridge.command(NAMES, [pulses[n] for n in NAMES])
                done.wait(0.02)
        threading.Thread(target=run, daemon=True).start()

    def overrides_since(self, t):
        return [fields for ts, fields in list(self.peer.overrides) if ts >= t]

    def configured(self, timeout=8.0):
        return wait_until(lambda: all(self.peer.function(c) == 50 + c for c in range(1, 9)),
                        timeout)

    def close(self):
        self.command(None)
        self.bridge._running = False
        self.bridge.close()
        self.peer.close()


@pytest.fixture
def rigs(tmp_path):
    made = []

    def make(**kwargs):
        made.append(Rig(tmp_path, **kwargs))
        return made[-1]
    yield make
    for rig in made:
        rig.close()


def expected(pulses):
    """The first 8 override fields for a per-thruster command."""
    fields = [0] * 8
    for name, pulse in pulses.items():
        fields[CHANNELS[name] - 1] = int(round(pulse))
    return tuple(fields)


def test_functions_are_set_to_passthrough_then_restored_with_neutral_and_release(rigs,
                                                                                  tmp_path):
    rig = rigs()
    assert rig.configured(), rig.listener.log
    assert wait_until(lambda: rig.bridge.configured)
    saved_file = rig.bridge.restore_path
    assert saved_file.exists()  # kept until restored: a killed bridge leaves it
    start = time.monotonic()
    assert rig.bridge.stop() is True
    assert [rig.peer.function(c) for c in range(1, 9)] == list(range(33, 41))
    sent = rig.overrides_since(start)
    assert [f[:8] for f in sent[:3]] == [NEUTRAL] * 3
    assert sent[3] == (0,) * 8 + (65535,) * 10  # released: channels 1-8 by 0
    assert not saved_file.exists()


def test_overrides_carry_the_command_at_the_rate_with_heartbeats(rigs):
    rig = rigs(armed=True)
    assert rig.configured()
    pulses = {n: 1500 + 40 * (i + 1) * (-1) ** i for i, n in enumerate(NAMES)}
    rig.command(pulses)
    t0 = time.monotonic()
    time.sleep(0.6)
    rig.command(None)
    sent = rig.overrides_since(t0 + 0.1)
    assert sent and all(f[:8] == expected(pulses) for f in sent[:len(sent) // 2])
    assert all(f[8:] == (65535,) * 10 for f in sent)  # unmapped: no change
    # no command: neutral keep-alives at ardusub.rate (50 Hz)
    time.sleep(CONFIG.command_timeout + 0.1)
    t1 = time.monotonic()
    time.sleep(1.0)
    count = len(rig.overrides_since(t1))
    assert 35 <= count <= 65, count
    assert all(f[:8] == NEUTRAL for f in rig.overrides_since(t1))
    # the peer's outputs follow (passthrough)
    outputs = rig.peer.outputs
    assert all(outputs[c] == 1500 for c in range(1, 9))
    # GCS heartbeats at 1 Hz, as SYSID_MYGCS
    beats = [t for t, system in rig.peer.gcs_heartbeats if system == 255]
    assert {s for _, s in rig.peer.gcs_heartbeats} == {255} and len(beats) >= 2
    assert all(0.5 <= b - a <= 1.6 for a, b in zip(beats, beats[1:]))


def test_disarmed_only_neutral_and_after_arming_only_newer_commands(rigs):
    rig = rigs(armed=False)
    assert rig.configured()
    pulses = {n: 1700.0 for n in NAMES}
    rig.command(pulses)
    t0 = time.monotonic()
    time.sleep(0.5)
    assert all(f[:8] == NEUTRAL for f in rig.overrides_since(t0))
    assert all(rig.peer.outputs[c] == 1500 for c in range(1, 9))
    rig.command(None)
    time.sleep(0.1)
    rig.peer.set_armed(True)
    assert wait_until(lambda: rig.bridge.state.armed, 3)
    t1 = time.monotonic()
    time.sleep(0.3)  # armed, but the last command is from before the arming
    assert all(f[:8] == NEUTRAL for f in rig.overrides_since(t1))
    rig.command(pulses)
    assert wait_until(lambda: rig.peer.outputs[1] == 1700, 2)
    rig.peer.set_armed(False)
    assert wait_until(lambda: not rig.bridge.state.armed, 3)
    t2 = time.monotonic()
    time.sleep(0.3)
    assert all(f[:8] == NEUTRAL for f in rig.overrides_since(t2))


def test_passthrough_outputs_follow_overrides_even_disarmed_without_the_interlock(rigs):
    rig = rigs(armed=False, **{'ardusub.require_armed': False})
    assert rig.configured()
    rig.command({n: 1650.0 for n in NAMES})
    assert wait_until(lambda: all(rig.peer.outputs[c] == 1650 for c in range(1, 9)), 2)


def test_a_stale_command_gives_neutral_within_the_timeout_and_a_period(rigs):
    rig = rigs(armed=True)
    assert rig.configured()
    rig.command({n: 1600.0 for n in NAMES})
    time.sleep(0.3)
    rig.command(None)
    last = time.monotonic()
    assert wait_until(lambda: rig.peer.overrides[-1][1][:8] == NEUTRAL, 2)
    late = [f for ts, f in rig.peer.overrides
            if ts > last + CONFIG.command_timeout + 0.02 + 0.1 and f[:8] != NEUTRAL]
    assert late == []


def test_a_silent_bridge_lapses_and_the_vehicle_disarms_on_gcs_failsafe(rigs):
    rig = rigs(armed=True, fs_gcs_enable=2, **{'ardusub.require_armed': False})
    assert rig.configured()
    rig.command({n: 1600.0 for n in NAMES})
    assert wait_until(lambda: rig.peer.outputs[1] == 1600, 2)
    rig.command(None)
    rig.bridge._running = False  # killed: no more heartbeats or overrides, no stop sequence
    rig.bridge._thread.join(1)
    rig.bridge._stopping = True
    t0 = time.monotonic()
    assert wait_until(lambda: not rig.peer.armed, 4)
    assert time.monotonic() - t0 >= 2.0  # FS_GCS: about 2.5 s after the last heartbeat
    assert wait_until(lambda: rig.peer.outputs[1] == 1500, 3)  # RC_OVERRIDE_TIME 3 s
    assert time.monotonic() - t0 >= 2.5


def test_link_loss_then_back_resumes_with_fresh_commands_only(rigs):
    rig = rigs(armed=True)
    assert rig.configured()
    old = {n: 1600.0 for n in NAMES}
    new = {n: 1700.0 for n in NAMES}
    rig.command(old)
    assert wait_until(lambda: rig.peer.outputs[1] == 1600, 2)
    rig.peer.silence(5.0)
    lost_at = time.monotonic()
    assert wait_until(lambda: not rig.bridge.state.up, 4)
    time.sleep(0.5)
    rig.command(None)  # the commands stop during the outage, then come back new
    time.sleep(0.6)
    rig.command(new)
    back = lost_at + 5.0
    assert wait_until(lambda: rig.bridge.state.up, 8)
    assert wait_until(lambda: rig.peer.outputs[1] == 1700, 3)
    resumed = next(ts for ts, f in rig.peer.overrides if ts >= back and f[0] == 1700)
    assert resumed - back <= 2.0
    after = [f[:8] for ts, f in rig.peer.overrides if ts >= back]
    assert all(f in (NEUTRAL, expected(new)) for f in after)  # never the old command
    assert rig.bridge.state.link_ups == 2


def test_an_autopilot_reboot_resets_the_functions_and_passthrough_is_set_again(rigs):
    rig = rigs()
    assert rig.configured()
    time.sleep(1.5)  # up a while: its boot time then goes back at the reboot
    rig.peer.reboot(downtime=0.5)
    assert [rig.peer.function(c) for c in range(1, 9)] == list(range(33, 41))
    assert rig.configured(timeout=8), rig.listener.log
    assert rig.bridge.state.reboots == 1
    assert rig.bridge.stop() is True
    assert [rig.peer.function(c) for c in range(1, 9)] == list(range(33, 41))


def test_battery_outputs_and_esc_telemetry_come_through(rigs):
    rig = rigs(armed=True, **{'ardusub.require_armed': False})
    assert rig.configured()
    rig.command({n: 1600.0 for n in NAMES})
    assert wait_until(lambda: rig.listener.output_msgs and rig.listener.output_msgs[-1].get(1)
                    == 1600, 3)
    assert wait_until(lambda: rig.bridge.counts.confirmed, 3)
    assert wait_until(lambda: any(s.get(1, 0) > 0 for s in rig.listener.speed_msgs), 3)
    speeds = [s for s in rig.listener.speed_msgs if s.get(1, 0) > 0][-1]
    assert speeds[1] == pytest.approx(100 * 8 * 2 * 3.141592653589793 / 60)
    assert wait_until(lambda: any(b.cells for b in rig.listener.batteries), 3)
    battery = [b for b in rig.listener.batteries if b.cells][-1]
    assert battery.voltage == 15.8 and battery.current == 12.34
    assert battery.cells == (3.95,) * 4 and battery.percentage == 0.8


def test_signed_link_works_and_a_wrong_key_gets_nothing_through(rigs):
    rig = rigs(peer_key=KEY, key=KEY)
    assert rig.configured()
    assert rig.bridge.link.mav.signing.goodsig_count > 0
    wrong = rigs(peer_key=bytes(32), key=KEY)
    time.sleep(1.5)  # the vehicle's heartbeats (1 Hz) came, badly signed
    assert not wrong.bridge.state.up
    assert wrong.bridge.link.bad_data > 0  # the vehicle's messages, badly signed
    assert wrong.peer.param_sets == [] and wrong.peer.overrides == []


def test_garbage_truncated_packets_and_other_systems_never_reach_the_vehicle(rigs):
    from pymavlink import mavutil
    rig = rigs(armed=True)
    assert rig.configured()
    pulses = {n: 1550.0 for n in NAMES}
    rig.command(pulses)
    rng = random.Random(1)
    other = mavutil.mavlink_connection(f'udpout:127.0.0.1:{rig.peer.port}', source_system=7,
                                       source_component=1, dialect='ardupilotmega')
    heartbeat = rig.peer.conn.mav.heartbeat_encode(12, 3, 0, 19, 3).pack(rig.peer.conn.mav)
    t0 = time.monotonic()
    for i in range(300):
        rig.peer.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
        rig.peer.send_raw(heartbeat[:rng.randrange(1, len(heartbeat))])  # truncated
        if i % 3 == 0:
            frame = bytearray(heartbeat)
            frame[rng.randrange(len(frame))] ^= 0xFF  # a flipped byte: bad CRC
            rig.peer.send_raw(bytes(frame))
        other.mav.heartbeat_send(12, 3, 0, 19, 3)  # another system: a disarmed submarine
        other.mav.param_value_send(b'SERVO1_FUNCTION', 33.0, 2, 1, 0)
        time.sleep(0.005)
    other.close()
    assert rig.bridge.link.bad_data > 0 and rig.bridge.link.foreign >= 300
    assert rig.bridge.state.up and rig.bridge.state.armed  # the other system changed nothing
    assert rig.bridge.configured
    sent = rig.overrides_since(t0)
    assert sent and all(f[:8] in (expected(pulses), NEUTRAL) for f in sent)
    assert sent[-1][:8] == expected(pulses)


def test_fuzzed_fields_from_the_vehicle_never_put_a_pulse_out_of_range(rigs):
    rig = rigs(armed=True)
    assert rig.configured()
    pulses = {n: 1450.0 for n in NAMES}
    rig.command(pulses)
    mav = rig.peer.conn.mav
    rng = random.Random(3)
    odd = [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e30, 51.0, 33.0]
    t0 = time.monotonic()
    for _ in range(200):
        with rig.peer.lock:  # the peer's own thread sends with the same MAVLink object
            mav.param_value_send(rng.choice([b'SERVO1_FUNCTION', b'SERVO17_FUNCTION', b'X',
                                             b'SERVO_FUNCTION']), rng.choice(odd), 2, 1, 0)
            mav.servo_output_raw_send(0, rng.randrange(3), *[rng.randrange(65536)
                                                             for _ in range(16)])
            mav.sys_status_send(0, 0, 0, 0, rng.randrange(65536), rng.randrange(-1, 32767),
                                rng.randrange(-1, 101), 0, 0, 0, 0, 0, 0)
            mav.esc_telemetry_1_to_4_send([0] * 4, [0] * 4, [0] * 4, [0] * 4,
                                          [rng.randrange(65536) for _ in range(4)],
                                          [rng.randrange(65536) for _ in range(4)])
            mav.system_time_send(0, rng.randrange(2 ** 32))
        time.sleep(0.004)
    assert rig.bridge._thread.is_alive()
    assert rig.configured(timeout=5)  # set back where a bogus PARAM_VALUE unsettled it
    sent = rig.overrides_since(t0)
    assert sent and all(f[:8] in (expected(pulses), NEUTRAL) for f in sent)
    assert all(math.isfinite(b.voltage) for b in rig.listener.batteries)
    assert not any('MAVLink loop' in line for line in rig.listener.log), rig.listener.log


def test_configure_outputs_false_leaves_the_functions_alone(rigs):
    rig = rigs(armed=True, **{'ardusub.configure_outputs': False})
    rig.command({n: 1600.0 for n in NAMES})
    assert wait_until(lambda: rig.peer.overrides and rig.peer.overrides[-1][1][0] == 1600, 3)
    assert rig.bridge.configured is None
    assert rig.bridge.stop() is True
    assert rig.peer.param_sets == []
    assert [rig.peer.function(c) for c in range(1, 9)] == list(range(33, 41))


def test_a_bad_url_or_missing_serial_device_is_one_line_naming_the_parameter(tmp_path):
    from sauvim_thrusters.ardusub.link import open_connection
    from sauvim_thrusters.vehicle.config import ConfigError
    for url in ('udpin:127.0.0.1:notaport', '/dev/does-not-exist', 'nonsense'):
        settings = read_settings({**PARAMS, 'ardusub.url': url}, CONFIG)
        with pytest.raises(ConfigError) as err:
            open_connection(settings)
        assert err.value.param == 'ardusub.url' and '\n' not in str(err.value)
    assert os.path.exists(tmp_path)
