"""The bridge's pure parts: settings validation, override packing per MAVLink's channel
ranges, the command check, the interlock, the output-function bookkeeping, telemetry."""

import math
from types import SimpleNamespace

import pytest

from sauvim_thrusters.ardusub.commands import (COMMANDS, NEUTRAL_DISARMED, NEUTRAL_LINK,
                                               NEUTRAL_REARMED, NEUTRAL_RELINKED, NEUTRAL_STALE,
                                               NO_CHANGE, Command, CommandCheck, Interlock,
                                               override_fields, release_fields)
from sauvim_thrusters.ardusub.outputs import (READ, SET, OutputFunctions, read_functions,
                                              write_functions)
from sauvim_thrusters.ardusub.settings import read_settings, read_signing_key
from sauvim_thrusters.ardusub.telemetry import (battery_from_sys_status, esc_speeds,
                                                merge_battery_status, servo_outputs)
from sauvim_thrusters.vehicle.config import ConfigError, load_config
from sauvim_thrusters.vehicle.params_file import read_params_file
from support import ROOT

HEAVY_ARDUSUB = ROOT / 'config' / 'bluerov2_heavy_ardusub.yaml'


@pytest.fixture(scope='module')
def heavy():
    params = read_params_file(str(HEAVY_ARDUSUB), 'ardusub_bridge')
    return params, load_config(str(HEAVY_ARDUSUB), 'ardusub_bridge')


# ArduSub's motor directions (AP_Motors6DOF factors, FRD there -> FLU here): a positive
# output of motor n pushes the vehicle along these
MOTOR_DIRECTIONS = {1: (-1, -1, 0), 2: (-1, 1, 0), 3: (1, -1, 0), 4: (1, 1, 0),
                    5: (0, 0, -1), 6: (0, 0, -1), 7: (0, 0, -1), 8: (0, 0, -1)}


@pytest.mark.parametrize('config, channels', [
    ('bluerov2_heavy_ardusub.yaml',  # vectored_6dof
     {'front_stbd': 1, 'front_port': 2, 'rear_stbd': 3, 'rear_port': 4,
      'vertical_front_stbd': 5, 'vertical_front_port': 6, 'vertical_rear_stbd': 7,
      'vertical_rear_port': 8}),
    ('bluerov2_ardusub.yaml',  # vectored
     {'front_stbd': 1, 'front_port': 2, 'rear_stbd': 3, 'rear_port': 4,
      'vertical_stbd': 5, 'vertical_port': 6}),
])
def test_the_configs_map_every_thruster_to_its_ardusub_motor(config, channels):
    path = str(ROOT / 'config' / config)
    cfg = load_config(path, 'ardusub_bridge')
    settings = read_settings(read_params_file(path, 'ardusub_bridge'), cfg)
    assert {o.name: o.channel for o in settings.outputs} == channels
    for t in cfg.thrusters:
        channel = channels[t.name]
        # the motor's side: starboard motors are the odd ones, at y < 0 in FLU
        assert (t.position[1] < 0) == (channel % 2 == 1), t.name
        if channel <= 4:
            assert (t.position[0] > 0) == (channel <= 2), t.name  # front horizontals 1, 2
        elif len(channels) == 8:
            assert (t.position[0] > 0) == (channel <= 6), t.name  # front verticals 5, 6
        dot = sum(a * b for a, b in zip(t.direction, MOTOR_DIRECTIONS[channel]))
        assert dot != 0, t.name
        # opposite to ArduSub's motor direction: pwm.forward below neutral
        assert (t.esc.pwm.forward < t.esc.pwm.neutral) == (dot < 0), t.name


@pytest.mark.parametrize('change, field, problem', [
    ({'thrusters.front_stbd.channel': 2}, 'thrusters.front_stbd.channel', "'front_port'"),
    ({'thrusters.front_port.channel': 17}, 'thrusters.front_port.channel', '<= 16'),
    ({'thrusters.front_port.channel': -1}, 'thrusters.front_port.channel', '>= 0'),
    ({'ardusub.rate': 500.0}, 'ardusub.rate', '<= 100'),
    ({'ardusub.url': ' '}, 'ardusub.url', 'empty'),
    ({'ardusub.signing_key_file': '/nonexistent/key'}, 'ardusub.signing_key_file',
     'cannot read'),
])
def test_a_bad_setting_is_a_configuration_error_naming_it(heavy, change, field, problem):
    params, cfg = heavy
    with pytest.raises(ConfigError) as err:
        read_settings({**params, **change}, cfg)
    assert err.value.param == field and problem in err.value.problem


def test_no_driven_thruster_is_an_error(heavy):
    params, cfg = heavy
    none = {k: 0 for k in params if k.endswith('.channel')}
    with pytest.raises(ConfigError, match='nothing to drive'):
        read_settings({**params, **none}, cfg)


def test_signing_key_file_holds_hex_or_a_passphrase(tmp_path):
    hex_file = tmp_path / 'hex'
    hex_file.write_text('ab' * 32 + '\n')
    assert read_signing_key(str(hex_file)) == bytes([0xab] * 32)
    phrase = tmp_path / 'phrase'
    phrase.write_text('correct horse\n')
    import hashlib
    assert read_signing_key(str(phrase)) == hashlib.sha256(b'correct horse').digest()
    empty = tmp_path / 'empty'
    empty.write_text('\n')
    with pytest.raises(ConfigError, match='empty'):
        read_signing_key(str(empty))


def test_override_fields_follow_the_per_range_rules():
    fields = override_fields({1: 1600, 9: 1400})
    assert len(fields) == 18
    assert fields[0] == 1600 and fields[8] == 1400
    assert all(v == NO_CHANGE for i, v in enumerate(fields) if i not in (0, 8))
    released = release_fields([2, 8, 9, 16])
    assert released[1] == 0 and released[7] == 0  # channels 1-8: 0 releases
    assert released[8] == 65534 and released[15] == 65534  # 9-18: UINT16_MAX-1 releases
    assert all(v == NO_CHANGE for i, v in enumerate(released) if i not in (1, 7, 8, 15))


def test_the_command_check_rejects_what_must_not_reach_the_vehicle(heavy):
    params, cfg = heavy
    settings = read_settings(params, cfg)
    check = CommandCheck(settings.outputs, cfg.names)
    names = list(cfg.names)
    good = check.check(names, [1500.4] * 8, 1.0)
    assert isinstance(good, Command) and set(good.pulses.values()) == {1500}
    for values, reason in (([math.nan] + [1500.0] * 7, 'outside'),
                           ([1e9] + [1500.0] * 7, 'outside'),
                           ([1099.0] + [1500.0] * 7, 'outside'),
                           ([math.inf] + [1500.0] * 7, 'outside')):
        result = check.check(names, values, 1.0)
        assert isinstance(result, str) and reason in result
    assert 'unknown' in check.check(['nope'], [1500.0], 1.0)
    assert 'no pulse' in check.check(names[:3], [1500.0] * 3, 1.0)
    assert 'names but' in check.check(names, [1500.0], 1.0)


def test_the_interlock_sends_neutral_unless_armed_linked_and_fresh():
    outputs = [SimpleNamespace(channel=1, neutral=1500), SimpleNamespace(channel=2,
                                                                         neutral=1500)]
    lock = Interlock(outputs, require_armed=True, command_timeout=0.5)
    neutral = {1: 1500, 2: 1500}
    command = Command({1: 1700, 2: 1300}, received=0.0)
    assert lock.decide(0.0, command) == (neutral, NEUTRAL_LINK)
    lock.update(0.1, link_up=True, armed=False)
    assert lock.decide(0.1, Command(command.pulses, 0.1)) == (neutral, NEUTRAL_DISARMED)
    lock.update(1.0, link_up=True, armed=True)
    # a command from before the arming is not used
    assert lock.decide(1.0, Command(command.pulses, 0.9)) == (neutral, NEUTRAL_REARMED)
    assert lock.decide(1.1, Command(command.pulses, 1.05)) == (command.pulses, COMMANDS)
    assert lock.decide(1.6, Command(command.pulses, 1.05)) == (neutral, NEUTRAL_STALE)
    lock.update(2.0, link_up=False, armed=True)
    lock.update(3.0, link_up=True, armed=True)
    assert lock.decide(3.0, Command(command.pulses, 2.9)) == (neutral, NEUTRAL_RELINKED)
    free = Interlock(outputs, require_armed=False, command_timeout=0.5)
    free.update(0.0, link_up=True, armed=False)
    assert free.decide(0.1, Command(command.pulses, 0.05)) == (command.pulses, COMMANDS)


def test_functions_are_saved_set_and_restored_with_confirmation():
    f = OutputFunctions([1, 9], retry_after=0.5)
    assert f.due(0.0) == [(READ, 1, None), (READ, 9, None)]
    assert f.due(0.1) == []  # waiting for the answers
    assert f.due(0.6) == [(READ, 1, None), (READ, 9, None)]  # sent again
    f.on_param_value('SERVO1_FUNCTION', 33.0)
    f.on_param_value('SERVO9_FUNCTION', 0.0)
    assert f.saved == {1: 33, 9: 0}
    assert f.due(0.7) == [(SET, 1, 51), (SET, 9, 59)]
    assert not f.configured
    f.on_param_value('SERVO1_FUNCTION', 51.0)
    f.on_param_value('SERVO9_FUNCTION', 59.0)
    assert f.configured and f.due(0.8) == []
    f.recheck()  # a reboot: defaults again
    f.on_param_value('SERVO1_FUNCTION', 33.0)
    assert f.saved == {1: 33, 9: 0} and not f.configured
    assert (SET, 1, 51) in f.due(0.9)
    f.on_param_value('SERVO1_FUNCTION', 51.0)
    f.on_param_value('SERVO9_FUNCTION', 59.0)
    f.begin_restore()
    assert f.due(1.0) == [(SET, 1, 33), (SET, 9, 0)] and not f.restored
    f.on_param_value('SERVO1_FUNCTION', 33.0)
    assert f.unrestored() == {9: 0}
    f.on_param_value('SERVO9_FUNCTION', 0.0)
    assert f.restored
    assert not f.on_param_value('SERVO3_FUNCTION', 35.0)  # not one of ours


def test_an_output_left_on_passthrough_is_restored_to_what_was_saved(tmp_path):
    path = tmp_path / 'saved.parm'
    write_functions(path, {1: 33, 2: 34}, 'header')
    assert read_functions(path) == {1: 33, 2: 34}
    f = OutputFunctions([1, 2, 3], retry_after=0.5, earlier=read_functions(path))
    f.on_param_value('SERVO1_FUNCTION', 51.0)
    f.on_param_value('SERVO3_FUNCTION', 53.0)
    assert f.saved == {1: 33, 3: 35}  # the file's, else ArduSub's default (motor 3)
    assert len(f.notes) == 2


def test_telemetry_values_and_unknown_markers():
    sys_status = SimpleNamespace(voltage_battery=15800, current_battery=1234,
                                 battery_remaining=80)
    battery = battery_from_sys_status(sys_status)
    assert battery.voltage == 15.8 and battery.current == 12.34 and battery.percentage == 0.8
    assert battery_from_sys_status(SimpleNamespace(voltage_battery=65535, current_battery=-1,
                                                   battery_remaining=-1)) is None
    status = SimpleNamespace(id=0, voltages=[3950] * 4 + [65535] * 6, voltages_ext=[0] * 4,
                             current_battery=-1, battery_remaining=-1)
    merged = merge_battery_status(battery, status)
    assert merged.cells == (3.95,) * 4 and merged.current == 12.34
    again = battery_from_sys_status(SimpleNamespace(voltage_battery=15700, current_battery=-1,
                                                    battery_remaining=-1), merged)
    assert again.voltage == 15.7 and again.cells == merged.cells and again.current == 12.34
    raw = SimpleNamespace(port=0, **{f'servo{i}_raw': (1500 + i if i <= 8 else 0)
                                     for i in range(1, 17)})
    assert servo_outputs(raw) == {i: 1500 + i for i in range(1, 9)}
    esc = SimpleNamespace(rpm=[600, 0, 0, 0], count=[5, 0, 1, 1],
                          get_type=lambda: 'ESC_TELEMETRY_5_TO_8')
    speeds = esc_speeds(esc)
    assert speeds.keys() == {5, 7, 8} and speeds[5] == pytest.approx(600 * 2 * math.pi / 60)


# ArduSub SITL's submarine (SIM_Submarine, the same factors as the mixer): output n at pulse p
# gives (p - 1500) / 400 times its (roll, pitch, yaw, throttle, forward, lateral) factors
SITL_FACTORS = {1: (0, 0, 1, 0, -1, 1), 2: (0, 0, -1, 0, -1, -1), 3: (0, 0, -1, 0, 1, 1),
                4: (0, 0, 1, 0, 1, -1), 5: (1, -1, 0, -1, 0, 0), 6: (-1, -1, 0, -1, 0, 0),
                7: (1, 1, 0, -1, 0, 0), 8: (-1, 1, 0, -1, 0, 0)}
SITL_VECTORED_VERTICALS = {5: (1, 0, 0, -1, 0, 0), 6: (-1, 0, 0, -1, 0, 0)}


@pytest.mark.parametrize('config', ['bluerov2_heavy_ardusub.yaml', 'bluerov2_ardusub.yaml'])
def test_the_pulses_push_an_ardusub_sitl_vehicle_along_the_commanded_axis(config):
    import numpy as np
    from sauvim_thrusters.allocation.allocator import make_allocator
    from sauvim_thrusters.models.thruster_model import ThrusterModels
    path = str(ROOT / 'config' / config)
    cfg = load_config(path, 'ardusub_bridge')
    settings = read_settings(read_params_file(path, 'ardusub_bridge'), cfg)
    channel = {o.name: o.channel for o in settings.outputs}
    factors = {**SITL_FACTORS, **(SITL_VECTORED_VERTICALS if len(channel) == 6 else {})}
    models = ThrusterModels.from_config(cfg)
    allocator = make_allocator(cfg, cfg.column('capacity'))
    axes = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')
    for k, axis in enumerate(axes):
        if axis not in cfg.controlled_axes:
            continue
        wrench = np.zeros(6)
        wrench[k] = 10.0 if k < 3 else 2.0
        voltage = models.thrust_to_voltage(allocator.allocate(wrench).thrust)
        sitl = np.zeros(6)  # FLU: Fx, Fy, Fz (up), Mx, My, Mz
        for t, v in zip(cfg.thrusters, voltage):
            out = (float(t.esc.pwm.to_pwm(v)) - 1500.0) / 400.0
            roll, pitch, yaw, throttle, forward, lateral = factors[channel[t.name]]
            sitl += out * np.array([forward, -lateral, throttle, roll, -pitch, -yaw])
        group = slice(0, 3) if k < 3 else slice(3, 6)
        assert sitl[k] > 0, (axis, sitl)
        others = np.delete(sitl[group], k % 3)
        assert np.all(np.abs(others) < 0.2 * sitl[k]), (axis, sitl)
        # a force's moments are not compared: SITL's factors leave out that the horizontal
        # thrusters sit below the centre of mass, which the allocator cancels with the
        # verticals (so SITL sees a pitch or roll moment there)
        if k >= 3:  # a pure moment moves the SITL vehicle in no direction
            assert np.all(np.abs(sitl[:3]) < 0.1 * sitl[k]), (axis, sitl)
