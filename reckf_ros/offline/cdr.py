"""Straight CDR decoding of the spec's fixed input types (no ROS, no rosbags).

The input topics of ``/work/shared/spec/interface.md`` have fixed types, so
their serialized layout is fixed too: after the header's ``frame_id`` (and,
for ``JointState``, the joint names) every field sits at a known offset. This
module reads them with precompiled :mod:`struct` formats instead of the
generic, per-field deserializer of ``rosbags``:

================================  ===========================================
``std_msgs/msg/Float64``          ``data``
``sensor_msgs/msg/Imu``           header, orientation, angular velocity,
                                  linear acceleration, the three covariances
``sensor_msgs/msg/JointState``    header, ``name``, ``position``,
                                  ``velocity``, ``effort``
``geometry_msgs/msg/TwistStamped`` header, ``twist.linear``, ``twist.angular``
================================  ===========================================

CDR (OMG XCDR1, as rosbag2 stores it): a 4-byte encapsulation header
(``00 01``: little endian, ``00 00``: big endian, then two option bytes),
then the fields, each primitive aligned to its own size *relative to the
end of the encapsulation header*; a string is a ``uint32`` length (with the
terminating NUL) and its bytes; a sequence is a ``uint32`` count and its
elements, whose alignment is applied only when the count is not zero (as
Fast CDR and ``rosbags`` do).

The decoded objects carry the same field names as ``rosbags``' and rclpy's
messages (so :class:`~reckf_ros.nodes.conversions.MessageFeeder` takes them
unchanged); float arrays are tuples of Python floats instead of numpy
arrays (the feeder only indexes them). ``test/test_cdr.py`` checks every
message of every fixture bag, and edge cases (empty arrays, every string
length modulo 8, big endian), equal to ``rosbags``' deserialization.
"""
from __future__ import annotations

import struct
from typing import Callable, Optional

__all__ = ['CdrError', 'DECODERS', 'decode', 'encode_float64']


class CdrError(ValueError):
    """The bytes are not a valid serialization of the type."""


class _Msg:
    __slots__ = ()

    def __repr__(self) -> str:
        fields = ', '.join(f'{k}={getattr(self, k)!r}' for k in self.__slots__)
        return f'{type(self).__name__}({fields})'

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and all(
            getattr(self, k) == getattr(other, k) for k in self.__slots__)


class Time(_Msg):
    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int):
        self.sec, self.nanosec = sec, nanosec


class Header(_Msg):
    __slots__ = ('stamp', 'frame_id')

    def __init__(self, stamp: Time, frame_id: str):
        self.stamp, self.frame_id = stamp, frame_id


class Vector3(_Msg):
    __slots__ = ('x', 'y', 'z')

    def __init__(self, x: float, y: float, z: float):
        self.x, self.y, self.z = x, y, z


class Quaternion(_Msg):
    __slots__ = ('x', 'y', 'z', 'w')

    def __init__(self, x: float, y: float, z: float, w: float):
        self.x, self.y, self.z, self.w = x, y, z, w


class Float64(_Msg):
    __slots__ = ('data',)

    def __init__(self, data: float):
        self.data = data


class Imu(_Msg):
    __slots__ = ('header', 'orientation', 'orientation_covariance', 'angular_velocity',
                 'angular_velocity_covariance', 'linear_acceleration',
                 'linear_acceleration_covariance')


class JointState(_Msg):
    __slots__ = ('header', 'name', 'position', 'velocity', 'effort')


class Twist(_Msg):
    __slots__ = ('linear', 'angular')

    def __init__(self, linear: Vector3, angular: Vector3):
        self.linear, self.angular = linear, angular


class TwistStamped(_Msg):
    __slots__ = ('header', 'twist')

    def __init__(self, header: Header, twist: Twist):
        self.header, self.twist = header, twist


# --------------------------------------------------------------- primitives
_ORDER = {1: '<', 0: '>'}
_U32 = {e: struct.Struct(e + 'I') for e in '<>'}
_STAMP = {e: struct.Struct(e + 'iII') for e in '<>'}     # sec, nanosec, len(frame_id)
_F64 = {e: struct.Struct(e + 'd') for e in '<>'}
_IMU = {e: struct.Struct(e + '37d') for e in '<>'}      # 4 + 9 + 3 + 9 + 3 + 9
_TWIST = {e: struct.Struct(e + '6d') for e in '<>'}
_ARRAYS: dict[tuple[str, int], struct.Struct] = {}


def _doubles(e: str, n: int) -> struct.Struct:
    s = _ARRAYS.get((e, n))
    if s is None:
        s = _ARRAYS[(e, n)] = struct.Struct(f'{e}{n}d')
    return s


def _endian(raw) -> str:
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in _ORDER:
        raise CdrError(f'not a CDR encapsulation header: {bytes(raw[:4])!r}')
    return _ORDER[raw[1]]


def _string(raw, pos: int, e: str) -> tuple[str, int]:
    """A CDR string at ``pos`` (absolute, already 4-aligned); (text, end)."""
    (n,) = _U32[e].unpack_from(raw, pos)
    end = pos + 4 + n
    if n == 0 or end > len(raw) or raw[end - 1] != 0:
        raise CdrError(f'bad string of length {n} at byte {pos}')
    return bytes(raw[pos + 4:end - 1]).decode(), end


def _align(pos: int, n: int) -> int:
    """``pos`` (absolute, body starts at 4) moved to an ``n``-aligned body offset."""
    return ((pos - 4 + n - 1) & -n) + 4


def _header(raw, e: str) -> tuple[Header, int]:
    sec, nsec, n = _STAMP[e].unpack_from(raw, 4)
    end = 16 + n
    if n == 0 or end > len(raw) or raw[end - 1] != 0:
        raise CdrError(f'bad frame_id of length {n}')
    return Header(Time(sec, nsec), bytes(raw[16:end - 1]).decode()), end


# ------------------------------------------------------------------ decoders
def decode_float64(raw) -> Float64:
    e = _endian(raw)
    return Float64(_F64[e].unpack_from(raw, 4)[0])


def decode_imu(raw) -> Imu:
    e = _endian(raw)
    header, pos = _header(raw, e)
    v = _IMU[e].unpack_from(raw, _align(pos, 8))
    msg = Imu()
    msg.header = header
    msg.orientation = Quaternion(v[0], v[1], v[2], v[3])
    msg.orientation_covariance = v[4:13]
    msg.angular_velocity = Vector3(v[13], v[14], v[15])
    msg.angular_velocity_covariance = v[16:25]
    msg.linear_acceleration = Vector3(v[25], v[26], v[27])
    msg.linear_acceleration_covariance = v[28:37]
    return msg


def decode_twist_stamped(raw) -> TwistStamped:
    e = _endian(raw)
    header, pos = _header(raw, e)
    v = _TWIST[e].unpack_from(raw, _align(pos, 8))
    return TwistStamped(header, Twist(Vector3(v[0], v[1], v[2]), Vector3(v[3], v[4], v[5])))


_NAMES_SEEN: dict = {}        # (endianness, bytes of the name list) -> (names, size)
_NAMES_SEEN_MAX = 64


def _names(raw, pos: int, e: str) -> tuple[list, int]:
    """JointState.name at ``pos`` (4-aligned); (names, end).

    A bag repeats one list of names in every message: the bytes of the last
    lists decoded are remembered and matched in place (``startswith`` at the
    offset, no copy), so a repeated list costs one comparison.
    """
    for (ce, block), (names, size) in _NAMES_SEEN.items():
        # the block starts with the count: a match is the whole list (strings
        # align to 4 and pos is 4-aligned, so the bytes do not depend on pos)
        if ce == e and raw.startswith(block, pos):
            return list(names), pos + size
    u32 = _U32[e]
    (count,) = u32.unpack_from(raw, pos)
    start, pos = pos, pos + 4
    if count > len(raw) - pos:
        raise CdrError(f'{count} joint names in {len(raw)} bytes')
    names = []
    for _ in range(count):
        pos = _align(pos, 4)
        name, pos = _string(raw, pos, e)
        names.append(name)
    if len(_NAMES_SEEN) >= _NAMES_SEEN_MAX:
        _NAMES_SEEN.clear()
    _NAMES_SEEN[(e, raw[start:pos])] = (tuple(names), pos - start)
    return names, pos


def decode_joint_state(raw) -> JointState:
    if not isinstance(raw, bytes):
        raw = bytes(raw)
    e = _endian(raw)
    header, pos = _header(raw, e)
    u32 = _U32[e]
    names, pos = _names(raw, _align(pos, 4), e)
    arrays = []
    for _ in range(3):                      # position, velocity, effort
        pos = _align(pos, 4)
        (n,) = u32.unpack_from(raw, pos)
        pos += 4
        if n:
            pos = _align(pos, 8)
            if pos + 8 * n > len(raw):
                raise CdrError(f'array of {n} doubles beyond the end ({len(raw)} bytes)')
            arrays.append(_doubles(e, n).unpack_from(raw, pos))
            pos += 8 * n
        else:
            arrays.append(())
    msg = JointState()
    msg.header, msg.name = header, names
    msg.position, msg.velocity, msg.effort = arrays
    return msg


#: msgtype -> decoder of its CDR bytes
DECODERS: dict[str, Callable] = {
    'std_msgs/msg/Float64': decode_float64,
    'sensor_msgs/msg/Imu': decode_imu,
    'sensor_msgs/msg/JointState': decode_joint_state,
    'geometry_msgs/msg/TwistStamped': decode_twist_stamped,
}


def decoder(msgtype: str) -> Optional[Callable]:
    """The straight decoder of ``msgtype``, or None when it is not one of the fixed types."""
    fn = DECODERS.get(msgtype)
    if fn is None:
        return None

    def checked(raw, _fn=fn):
        try:
            return _fn(raw)
        except CdrError:
            raise
        except (struct.error, IndexError, UnicodeDecodeError) as err:
            raise CdrError(f'{msgtype}: {err}') from None
    return checked


def decode(msgtype: str, raw):
    """One message of a fixed type from its CDR bytes (``KeyError`` for another type)."""
    fn = decoder(msgtype)
    if fn is None:
        raise KeyError(f'no straight decoder for {msgtype}')
    return fn(raw)


_PACK_F64_LE = struct.Struct('<d').pack
_PACK_U32_LE = struct.Struct('<I').pack
_PACK_STAMP_LE = struct.Struct('<iI').pack
_LE_HEADER = b'\x00\x01\x00\x00'


def encode_float64(value: float) -> bytes:
    """``std_msgs/msg/Float64`` as little-endian CDR (what rosbags serializes)."""
    return _LE_HEADER + _PACK_F64_LE(value)


def _put_string(out: list, pos: int, text: str) -> int:
    """A CDR string appended to ``out`` at body offset ``pos``: padding to 4, the
    length with the NUL, the UTF-8 bytes, the NUL; the new offset."""
    pad = -pos & 3
    data = text.encode()
    out.append(b'\x00' * pad + _PACK_U32_LE(len(data) + 1) + data + b'\x00')
    return pos + pad + 4 + len(data) + 1


def encode_diagnostic_array(sec: int, nanosec: int, statuses) -> bytes:
    """``diagnostic_msgs/msg/DiagnosticArray`` as little-endian CDR (byte for byte
    what rosbags serializes; ``test/test_cdr.py``), with an empty ``frame_id``.

    ``statuses``: ``(level, name, message, hardware_id, [(key, value), ...])``
    per ``DiagnosticStatus`` (``level`` the status byte: 0 OK ... 3 STALE).
    """
    out = [_PACK_STAMP_LE(sec, nanosec)]
    pos = _put_string(out, 8, '')                     # header.frame_id
    out.append(b'\x00' * (-pos & 3) + _PACK_U32_LE(len(statuses)))
    pos += (-pos & 3) + 4
    for level, name, message, hardware_id, values in statuses:
        out.append(bytes((level,)))
        pos += 1
        for text in (name, message, hardware_id):
            pos = _put_string(out, pos, text)
        out.append(b'\x00' * (-pos & 3) + _PACK_U32_LE(len(values)))
        pos += (-pos & 3) + 4
        for key, value in values:
            pos = _put_string(out, pos, key)
            pos = _put_string(out, pos, value)
    return _LE_HEADER + b''.join(out)
