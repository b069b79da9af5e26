"""wire: the hand-read CDR agrees with rclpy's serialiser; a layout that does not is not
used, loudly."""

import math

import numpy as np
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import BatteryState, JointState

from sauvim_thrusters.ros.messages import JointStateReader, fill_wrench, wrench_to_array
from sauvim_thrusters.ros.wire import (JointStateDecoder, JointStateEncoder, WrenchEncoder,
                                       decode_battery_voltage, decode_wrench, layout_holds,
                                       wire_layout_holds)

names = st.lists(st.text(alphabet='abcdefghij_XYZ0123456789', min_size=0, max_size=13),
                 max_size=9)
floats = st.floats(allow_nan=False, width=64)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))


def test_the_layout_check_passes_on_this_middleware():
    assert wire_layout_holds()


@settings(max_examples=200, deadline=None)
@given(names=names, frame=st.text(max_size=20), stamp=stamps, data=st.data())
def test_decoding_matches_the_serialiser(names, frame, stamp, data):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    msg.name = names
    for field in ('position', 'velocity', 'effort'):
        setattr(msg, field, data.draw(st.lists(floats, max_size=9)))
    wire = serialize_message(msg)
    ref = deserialize_message(wire, JointState)  # the oracle (C strings end at a NUL)
    decoder = JointStateDecoder()
    for _ in range(2):  # the second read reuses the cached names
        got = decoder.decode(wire)
        assert (got.sec, got.nanosec, got.frame_id, got.name) == (
            *stamp, ref.header.frame_id, list(ref.name))
        for field in ('position', 'velocity', 'effort'):
            assert getattr(got, field).tolist() == list(getattr(ref, field))


@settings(max_examples=100, deadline=None)
@given(names=names.filter(len), stamp=stamps, data=st.data())
def test_encoded_joint_states_deserialise_to_what_was_filled_in(names, stamp, data):
    n = len(names)
    velocity = np.array(data.draw(st.lists(floats, min_size=n, max_size=n)))
    effort = np.array(data.draw(st.lists(floats, min_size=n, max_size=n)))
    encoder = JointStateEncoder(names, 'base_link', ('velocity', 'effort'))
    msg = deserialize_message(encoder.encode(*stamp, velocity, effort), JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == stamp
    assert msg.header.frame_id == 'base_link' and list(msg.name) == names
    assert list(msg.velocity) == velocity.tolist() and list(msg.effort) == effort.tolist()
    assert len(msg.position) == 0


@settings(max_examples=100, deadline=None)
@given(frame=st.text(max_size=20), stamp=stamps,
       values=st.lists(floats, min_size=6, max_size=6))
def test_wrenches_both_ways(frame, stamp, values):
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    fill_wrench(msg, values)
    wire = serialize_message(msg)
    ref = deserialize_message(wire, WrenchStamped)  # the oracle (C strings end at a NUL)
    sec, nanosec, got_frame, wrench = decode_wrench(wire)
    assert (sec, nanosec, got_frame, wrench.tolist()) == (*stamp, ref.header.frame_id, values)
    back = deserialize_message(WrenchEncoder(frame).encode(*stamp, np.array(values)),
                               WrenchStamped)
    assert back.header.frame_id == ref.header.frame_id
    assert wrench_to_array(back.wrench).tolist() == values


@settings(max_examples=100, deadline=None)
@given(frame=st.text(max_size=20), voltage=st.floats(width=32),
       cells=st.lists(st.floats(width=32), max_size=6), location=st.text(max_size=8))
def test_battery_voltage_as_the_serialiser_gives_it(frame, voltage, cells, location):
    msg = BatteryState()
    msg.header.frame_id = frame
    msg.voltage, msg.cell_voltage, msg.location = voltage, cells, location
    msg.current = msg.percentage = math.nan
    wire = serialize_message(msg)
    ref = deserialize_message(wire, BatteryState).voltage  # the oracle
    got = decode_battery_voltage(wire)
    assert got == ref or (math.isnan(got) and math.isnan(ref))
    assert decode_battery_voltage(wire[:-1 - len(location)]) is None  # cut short
    assert decode_battery_voltage(b'\x00\x01\x00\x00' + b'\xff' * 40) is None


def test_bytes_that_are_no_message_are_rejected_not_raised():
    good = serialize_message(JointState(name=['a'], effort=[1.0]))
    for bad in (b'', b'\x00\x01\x00\x00', good[:9], good[:-4] + b'\xff' * 4,
                b'\x00\x01\x00\x00' + b'\xff' * 40):
        got = JointStateDecoder().decode(bad)
        assert got is None or isinstance(JointStateReader(['a'], 'effort').read(got),
                                         (str, np.ndarray))
        assert JointStateReader(['a'], 'effort').read(None) == \
            'not a JointState (undecodable message)'
        assert decode_wrench(bad) is None or len(decode_wrench(bad)[3]) == 6


def _big_endian(serialize):
    """A serialiser of another layout: big-endian CDR (what a changed rmw could emit)."""
    def changed(msg):
        data = bytearray(serialize(msg))
        data[:2] = b'\x00\x00'
        return bytes(data)
    return changed


def _shifted(serialize):
    """A serialiser whose payload starts 4 bytes later (a changed header)."""
    def changed(msg):
        data = serialize(msg)
        return data[:4] + b'\x00' * 4 + data[4:]
    return changed


def test_a_changed_layout_is_refused():
    assert layout_holds(serialize_message, deserialize_message)
    assert not layout_holds(_big_endian(serialize_message), deserialize_message)
    assert not layout_holds(_shifted(serialize_message), deserialize_message)


def test_a_changed_layout_falls_back_to_messages_with_a_warning(monkeypatch, capfd):
    from sauvim_thrusters.ros import wire
    monkeypatch.setattr(wire, 'serialize_message', _shifted(serialize_message))
    wire_layout_holds.cache_clear()
    try:
        assert not wire_layout_holds()
        assert isinstance(JointStateEncoder(['a'], 'f').encode(1, 2, [3.0]), JointState)
        assert isinstance(WrenchEncoder('f').encode(1, 2, [0.0] * 6), WrenchStamped)
    finally:
        wire_layout_holds.cache_clear()
    assert 'not the one the hand-written codec reads' in capfd.readouterr().err


def test_the_codec_can_be_turned_off(monkeypatch):
    monkeypatch.setenv('SAUVIM_WIRE', 'messages')
    wire_layout_holds.cache_clear()
    try:
        assert not wire_layout_holds()
        got = JointStateDecoder().decode(serialize_message(JointState(name=['a'],
                                                                      effort=[2.0])))
        assert got.name == ['a'] and got.effort.tolist() == [2.0]
    finally:
        wire_layout_holds.cache_clear()


def test_the_reader_orders_rejects_and_checks_values():
    reader = JointStateReader(['a', 'b'], 'effort')
    assert reader.read(JointState(name=['b', 'a'], effort=[2.0, 1.0])).tolist() == [1.0, 2.0]
    assert reader.read(JointState(name=['a'], effort=[1.0])) == 'missing thruster name(s): b'
    assert reader.read(JointState(name=['a', 'c'], effort=[1.0, 0.0])) == \
        'unknown thruster name(s): c'
    assert reader.read(JointState(name=['a', 'a'], effort=[1.0, 0.0])) == \
        'duplicated thruster names'
    assert reader.read(JointState(name=['a', 'b'], effort=[1.0])) == \
        '2 names but 1 effort values'
    assert 'non-finite' in reader.read(JointState(name=['a', 'b'], effort=[1.0, math.inf]))
