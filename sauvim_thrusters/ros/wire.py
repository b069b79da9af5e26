"""JointState and WrenchStamped as the bytes the middleware carries (a CDR codec), and the
voltage of a BatteryState.

Most of what a message costs in rclpy is the Python message: building one, converting it
to C and serialising it on publish, deserialising it into fresh Python objects on receipt.
The hot topics skip that: publishers send serialised bytes from a template (stamp and
float fields filled in), raw subscriptions read the CDR straight into numpy views. The
layouts are checked once against rclpy's own serialiser (the rmw's CDR); if the check
fails, the ordinary message path is taken, as it is for a message in another encoding.

SAUVIM_WIRE=messages turns the codec off (the with/without benchmark: benchmarks/bench_pipeline.py
--wire); a layout that does not match (another rclpy or rmw) turns it off with a warning.
"""

from __future__ import annotations

import functools
import os
import struct
from typing import Callable

import numpy as np
import rclpy.logging
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import BatteryState, JointState

from .messages import fill_wrench, wrench_to_array

WIRE_ENV = 'SAUVIM_WIRE'

_CDR_LE = b'\x00\x01'  # encapsulation of little-endian plain CDR
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_F32 = struct.Struct('<f')
_EMPTY = np.zeros(0)
_JOINT_STATE_FIELDS = ('position', 'velocity', 'effort')
_MALFORMED = (struct.error, ValueError, UnicodeDecodeError)


def _align(p: int, size: int) -> int:
    """Offset ``p`` aligned to ``size``, relative to the payload after the 4-byte header."""
    return 4 + ((p - 4 + size - 1) & -size)


def _string(data: bytes, p: int) -> tuple[str, int]:
    p = _align(p, 4)
    length = _U32.unpack_from(data, p)[0]  # with the terminating NUL
    start = p + 4
    if start + length > len(data):
        raise ValueError('string beyond the message')
    return data[start:start + max(length - 1, 0)].decode(), start + length


def _doubles(data: bytes, p: int) -> tuple[np.ndarray, int, int]:
    """(values, offset of the first value, offset after) of a float64 sequence."""
    p = _align(p, 4)
    count = _U32.unpack_from(data, p)[0]
    if not count:
        return _EMPTY, p + 4, p + 4
    start = _align(p + 4, 8)
    return np.frombuffer(data, dtype='<f8', count=count, offset=start), start, start + 8 * count


class DecodedJointState:
    """A JointState read from its bytes: stamp, frame, names, read-only float arrays."""

    __slots__ = ('sec', 'nanosec', 'frame_id', 'name', 'position', 'velocity', 'effort',
                 'offsets')

    @property
    def stamp_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec


def _parse_names(data: bytes) -> tuple[str, list[str], int]:
    """(frame_id, names, offset after them) of JointState bytes."""
    frame, p = _string(data, 12)
    p = _align(p, 4)
    count = _U32.unpack_from(data, p)[0]
    if count > len(data):
        raise ValueError('name count beyond the message')
    p += 4
    names = []
    for _ in range(count):
        name, p = _string(data, p)
        names.append(name)
    return frame, names, p


def _parse_fields(data: bytes, frame: str, names: list[str], p: int) -> DecodedJointState:
    """The rest of JointState bytes, from offset ``p`` after the names."""
    out = DecodedJointState()
    out.sec, out.nanosec = _STAMP.unpack_from(data, 4)
    out.frame_id, out.name, out.offsets = frame, names, {}
    for field in _JOINT_STATE_FIELDS:
        values, out.offsets[field], p = _doubles(data, p)
        setattr(out, field, values)
    return out


def _parse_joint_state(data: bytes) -> DecodedJointState:
    return _parse_fields(data, *_parse_names(data))


def _from_message(msg: JointState) -> DecodedJointState:
    out = DecodedJointState()
    out.sec, out.nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
    out.frame_id = msg.header.frame_id
    out.name = list(msg.name)
    for field in _JOINT_STATE_FIELDS:
        setattr(out, field, np.asarray(getattr(msg, field), dtype=float))
    out.offsets = {}
    return out


class JointStateDecoder:
    """Reads the JointState bytes of a raw subscription.

    Frame and names are decoded again only when their bytes differ from the last
    message's (a stream keeps them); callers must not modify the names list.
    """

    def __init__(self):
        self._names = None

    def decode(self, data: bytes) -> DecodedJointState | None:
        """None for bytes that are not a JointState."""
        if data[:2] == _CDR_LE and wire_layout_holds():
            try:
                cached = self._names
                if cached is not None and data.startswith(cached[0], 12):
                    frame, names, p = cached[1], cached[2], 12 + len(cached[0])
                else:
                    frame, names, p = _parse_names(data)
                    self._names = (data[12:p], frame, names)
                return _parse_fields(data, frame, names, p)
            except _MALFORMED:
                pass  # not the layout expected: the serialiser judges
        msg = _deserialize(data, JointState)
        return None if msg is None else _from_message(msg)


def _parse_wrench(data: bytes) -> tuple[int, int, str, np.ndarray]:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    frame, p = _string(data, 12)
    return sec, nanosec, frame, np.frombuffer(data, dtype='<f8', count=6, offset=_align(p, 8))


def _decode(data: bytes, parse: Callable, msg_type, from_message: Callable):
    """``parse(data)`` where the hand-read layout holds and the bytes fit it, else
    ``from_message`` of the serialiser's message; None for bytes that are no msg_type."""
    if data[:2] == _CDR_LE and wire_layout_holds():
        try:
            return parse(data)
        except _MALFORMED:
            pass  # not the layout expected: the serialiser judges
    msg = _deserialize(data, msg_type)
    return None if msg is None else from_message(msg)


def _wrench_of_message(msg: WrenchStamped) -> tuple[int, int, str, np.ndarray]:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            wrench_to_array(msg.wrench))


def decode_wrench(data: bytes) -> tuple[int, int, str, np.ndarray] | None:
    """(sec, nanosec, frame_id, [Fx, Fy, Fz, Mx, My, Mz]) of a raw WrenchStamped; None
    for bytes that are not one."""
    return _decode(data, _parse_wrench, WrenchStamped, _wrench_of_message)


def _parse_battery_voltage(data: bytes) -> float:
    _, p = _string(data, 12)  # the header's frame_id, after the stamp
    p = _align(p, 4)
    voltage = _F32.unpack_from(data, p)[0]
    p += 7 * 4 + 4  # the voltage and six more float32, four uint8
    for _ in range(2):  # cell_voltage, cell_temperature: float32 sequences
        p = _align(p, 4)
        p += 4 + 4 * _U32.unpack_from(data, p)[0]
    for _ in range(2):  # location, serial_number
        _, p = _string(data, p)
    if p > len(data):
        raise ValueError('BatteryState shorter than its fields')
    return voltage


def decode_battery_voltage(data: bytes) -> float | None:
    """``voltage`` of a raw BatteryState (its float32 as a Python float, as rclpy gives
    it; the allocator reads nothing else of the message); None for bytes that are not one."""
    return _decode(data, _parse_battery_voltage, BatteryState, lambda msg: msg.voltage)


def _deserialize(data: bytes, msg_type):
    """The message, or None for bytes the serialiser refuses (a raw subscription gets
    whatever a publisher sent; the node rejects it and keeps running)."""
    try:
        return deserialize_message(data, msg_type)
    except Exception:  # noqa: BLE001 -- the rmw's error types vary; any failure is a reject
        return None


class _Template:
    """A serialised message whose stamp and float64 runs are overwritten per publish."""

    def __init__(self, msg, runs: list[tuple[int, int]], serialize: Callable):
        self.data = bytearray(serialize(msg))
        self.view = memoryview(self.data)
        self.slices = [slice(start, start + 8 * count) for start, count in runs]

    def fill(self, sec: int, nanosec: int, values) -> bytes:
        _STAMP.pack_into(self.data, 4, sec, nanosec)
        for where, v in zip(self.slices, values, strict=True):
            self.view[where] = np.asarray(v, dtype='<f8').tobytes()  # a wrong length raises
        return bytes(self.data)


class JointStateEncoder:
    """JointState of fixed names and frame; ``encode`` fills the stamp and ``fields``.

    Returns what a publisher takes: serialised bytes, or (no wire layout) the message.
    """

    def __init__(self, names, frame_id: str, fields: tuple[str, ...] = ('effort',),
                 wire: bool | None = None, serialize: Callable = serialize_message):
        self.names = list(names)
        self.fields = tuple(fields)
        n = len(self.names)
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.name = self.names
        for field in self.fields:
            setattr(msg, field, [0.0] * n)
        self._message = msg
        self._template = None
        if wire_layout_holds() if wire is None else wire:
            layout = _parse_joint_state(serialize(msg))
            self._template = _Template(msg, [(layout.offsets[f], n) for f in self.fields],
                                       serialize)

    def encode(self, sec: int, nanosec: int, *values) -> bytes | JointState:
        if self._template is not None:
            return self._template.fill(sec, nanosec, values)
        msg = self._message
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        for field, v in zip(self.fields, values, strict=True):
            setattr(msg, field, np.asarray(v, dtype=float).tolist())
        return msg


class WrenchEncoder:
    """WrenchStamped of a fixed frame; ``encode`` fills the stamp and the six components."""

    def __init__(self, frame_id: str, wire: bool | None = None,
                 serialize: Callable = serialize_message):
        msg = WrenchStamped()
        msg.header.frame_id = frame_id
        self._message = msg
        self._template = None
        if wire_layout_holds() if wire is None else wire:
            _, p = _string(serialize(msg), 12)
            self._template = _Template(msg, [(_align(p, 8), 6)], serialize)

    def encode(self, sec: int, nanosec: int, values) -> bytes | WrenchStamped:
        if self._template is not None:
            return self._template.fill(sec, nanosec, (values,))
        msg = self._message
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        fill_wrench(msg, values)
        return msg


@functools.cache
def wire_layout_holds() -> bool:
    """Whether the hand-read layouts are in use: they match rclpy's serialiser here, both
    ways, and SAUVIM_WIRE does not turn them off. A mismatch is logged as a warning.

    Asked once, when the first node needs it: the serialiser loads the middleware, which
    must not happen before rclpy.init (a participant started early is not discovered).
    """
    choice = os.environ.get(WIRE_ENV, 'codec')
    if choice == 'messages':
        return False
    if choice != 'codec':
        _logger().warning(f"{WIRE_ENV}='{choice}' is not one of: codec, messages; "
                          'using the codec')
    if layout_holds(serialize_message, deserialize_message):
        return True
    _logger().warning('the serialised JointState/WrenchStamped/BatteryState layout of this '
                      'rclpy/rmw is not the one the hand-written codec reads: using rclpy '
                      'messages (slower)')
    return False


def _logger():
    return rclpy.logging.get_logger('sauvim_thrusters.ros.wire')


def layout_holds(serialize: Callable, deserialize: Callable) -> bool:
    """Do the hand-read layouts match what ``serialize``/``deserialize`` make, both ways?"""
    try:
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = 1_700_000_123, 456_789
        js.header.frame_id = 'odd_frame'
        js.name = ['a', 'bb', 'ccc', 'dddd', 'eeeee']
        js.position = [1.5]
        js.effort = [-2.25, 3.0e-300, 7.0, 1e6, -0.0]
        data = serialize(js)
        if data[:2] != _CDR_LE:
            return False
        got = _parse_joint_state(data)
        if ((got.sec, got.nanosec, got.frame_id, got.name) != (
                1_700_000_123, 456_789, 'odd_frame', js.name)
                or got.position.tolist() != [1.5] or len(got.velocity)
                or got.effort.tolist() != js.effort.tolist()):
            return False
        encoder = JointStateEncoder(js.name, 'f', ('velocity', 'effort'), wire=True,
                                    serialize=serialize)
        back = deserialize(encoder.encode(5, 6, [1.0, 2, 3, 4, 5], [-1.0, 0, 0, 0, 9]),
                           JointState)
        if ((back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id,
             back.name) != (5, 6, 'f', js.name) or back.velocity.tolist() != [1, 2, 3, 4, 5]
                or back.effort.tolist() != [-1, 0, 0, 0, 9] or len(back.position)):
            return False
        for frame in ('', 'battery_frame'):
            bs = BatteryState()
            bs.header.frame_id = frame
            bs.voltage, bs.temperature, bs.current = 15.25, -1.5, 2.0
            bs.cell_voltage = [3.5, 3.75]
            bs.location, bs.serial_number = 'slot', 'sn'
            if _parse_battery_voltage(serialize(bs)) != 15.25:
                return False
        ws = WrenchStamped()
        ws.header.stamp.sec, ws.header.stamp.nanosec = 7, 8
        ws.header.frame_id = 'frame_of_nine'
        values = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0]
        fill_wrench(ws, values)
        sec, nanosec, frame, wrench = _parse_wrench(serialize(ws))
        if (sec, nanosec, frame, wrench.tolist()) != (7, 8, 'frame_of_nine', values):
            return False
        back = deserialize(WrenchEncoder('b', wire=True, serialize=serialize).encode(
            3, 4, values), WrenchStamped)
        return ((back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id,
                 wrench_to_array(back.wrench).tolist()) == (3, 4, 'b', values))
    except Exception:  # noqa: BLE001 -- whatever a changed layout breaks, the answer is no
        return False
