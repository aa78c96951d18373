"""The straight CDR decoders equal rosbags' deserialization, field for field."""
import math
import pathlib

import numpy as np
import pytest

from reckf_ros.offline import cdr
from reckf_ros.offline.bag_io import read_raw, typestore

TOP = pathlib.Path(__file__).resolve().parents[1]
FIXTURES = sorted(p.parent for p in (TOP / 'bags').glob('*/metadata.yaml'))


def same(ours, ref, path='msg'):
    """Every field of the rosbags message ``ref`` equals ours (arrays by value, NaN == NaN)."""
    fields = getattr(ref, '__dataclass_fields__', None)
    if fields is not None:
        for name in fields:
            if name == '__msgtype__':
                continue
            same(getattr(ours, name), getattr(ref, name), f'{path}.{name}')
        return
    if isinstance(ref, np.ndarray):
        got = np.asarray(ours, dtype=float)
        assert got.shape == ref.shape, path
        assert np.array_equal(got, ref, equal_nan=True), path
        assert all(type(v) is float for v in ours), path
        return
    if isinstance(ref, float) and math.isnan(ref):
        assert isinstance(ours, float) and math.isnan(ours), path
        return
    assert type(ours) is type(ref) or (isinstance(ref, list) and isinstance(ours, list)), path
    assert ours == ref, f'{path}: {ours!r} != {ref!r}'


@pytest.mark.sim
@pytest.mark.parametrize('bag', FIXTURES, ids=lambda p: p.name)
def test_every_fixture_message_decodes_as_rosbags_does(bag):
    ts = typestore()
    seen = set()
    for _topic, msgtype, _t, raw in read_raw(bag):
        same(cdr.decode(msgtype, raw), ts.deserialize_cdr(raw, msgtype))
        seen.add(msgtype)
    assert seen == set(cdr.DECODERS)          # every fixed type is in every fixture


def _types():
    ts = typestore()
    t = ts.types
    return ts, t


def _header(t, sec, nsec, frame):
    return t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                    frame_id=frame)


def edge_messages():
    """Messages that move every field after the strings through each alignment."""
    ts, t = _types()
    rng = np.random.default_rng(3)
    out = []
    for n_frame in range(0, 9):                          # every frame_id length mod 8
        frame = 'f' * n_frame
        h = _header(t, -5 + n_frame, 999_999_999 - n_frame, frame)
        vec = lambda: t['geometry_msgs/msg/Vector3'](*map(float, rng.normal(size=3)))
        out.append(('sensor_msgs/msg/Imu', t['sensor_msgs/msg/Imu'](
            header=h, orientation=t['geometry_msgs/msg/Quaternion'](0.1, -0.2, 0.3, 0.9),
            orientation_covariance=rng.normal(size=9), angular_velocity=vec(),
            angular_velocity_covariance=np.full(9, -1.0), linear_acceleration=vec(),
            linear_acceleration_covariance=np.array([np.nan, np.inf, -np.inf, 0, -0.0,
                                                     1e-300, 1e300, 5e-324, 1.0]))))
        out.append(('geometry_msgs/msg/TwistStamped', t['geometry_msgs/msg/TwistStamped'](
            header=h, twist=t['geometry_msgs/msg/Twist'](linear=vec(), angular=vec()))))
        for names, sizes in ((['a', 'bb', 'ccc', 'dddd'], (0, 4, 4)),
                             (['é', 'jöint', '', 'x' * 13], (4, 0, 4)),
                             ([], (0, 0, 0)),
                             (['w'] * n_frame, (n_frame, n_frame, 0)),
                             (['one'], (1, 0, 1)),
                             (['a', 'b'], (0, 0, 2))):
            arr = [rng.normal(size=k) for k in sizes]
            out.append(('sensor_msgs/msg/JointState', t['sensor_msgs/msg/JointState'](
                header=h, name=list(names), position=arr[0], velocity=arr[1], effort=arr[2])))
    for value in (0.0, -0.0, 1270.5, math.nan, math.inf, -1e-310):
        out.append(('std_msgs/msg/Float64', t['std_msgs/msg/Float64'](data=value)))
    return ts, out


@pytest.mark.parametrize('little_endian', [True, False], ids=['le', 'be'])
def test_edge_cases_decode_as_rosbags_does(little_endian):
    ts, messages = edge_messages()
    for msgtype, msg in messages:
        raw = bytes(ts.serialize_cdr(msg, msgtype, little_endian=little_endian))
        assert raw[1] == int(little_endian)
        same(cdr.decode(msgtype, raw), ts.deserialize_cdr(raw, msgtype), msgtype)


def test_encode_float64_is_what_rosbags_serializes():
    ts, t = _types()
    for value in (0.0, 1270.0, -1.5e-7, math.inf):
        ref = bytes(ts.serialize_cdr(t['std_msgs/msg/Float64'](data=value), 'std_msgs/msg/Float64'))
        assert cdr.encode_float64(value) == ref


@pytest.mark.parametrize('statuses', [
    [],
    [(0, 'mass_node: mass estimator', 'converged', '', [])],
    [(1, 'a', 'not converged', 'hw', [('estimate', '1515.7'), ('k', '')]),
     (3, 'cg_node: CG estimator', 'ünïcode ± 3 m/s²', '', [('x' * n, 'y' * (7 - n))
                                                          for n in range(8)])],
    [(2, '', '', '', [('', '')])],
], ids=['empty', 'one', 'alignment', 'empty-strings'])
def test_encode_diagnostic_array_is_what_rosbags_serializes(statuses):
    ts = typestore()
    t = ts.types
    msg = t['diagnostic_msgs/msg/DiagnosticArray'](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=1700000000,
                                                                               nanosec=123),
                                        frame_id=''),
        status=[t['diagnostic_msgs/msg/DiagnosticStatus'](
            level=level, name=name, message=message, hardware_id=hw,
            values=[t['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in values])
            for level, name, message, hw, values in statuses])
    ref = bytes(ts.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))
    assert cdr.encode_diagnostic_array(1700000000, 123, statuses) == ref


def test_encode_diagnostic_array_of_the_estimators_diagnostics():
    from reckf_ros.estimators import CGEstimator, MassEstimator
    ts = typestore()
    for est in (MassEstimator(), CGEstimator()):
        level, message, values = est.diagnostics()
        raw = cdr.encode_diagnostic_array(5, 6, [(1, est.node, message, '', list(values.items()))])
        back = ts.deserialize_cdr(raw, 'diagnostic_msgs/msg/DiagnosticArray')
        assert back.header.stamp.sec == 5 and back.header.stamp.nanosec == 6
        assert [(kv.key, kv.value) for kv in back.status[0].values] == list(values.items())
        assert back.status[0].message == message and back.status[0].level == 1


@pytest.mark.parametrize('msgtype', sorted(cdr.DECODERS))
def test_truncated_or_foreign_bytes_are_refused(msgtype):
    ts, messages = edge_messages()
    raw = next(bytes(ts.serialize_cdr(m, t)) for t, m in messages if t == msgtype)
    for cut in (0, 3, 4, len(raw) // 2, len(raw) - 1):
        with pytest.raises(cdr.CdrError):
            cdr.decode(msgtype, raw[:cut])
    with pytest.raises(cdr.CdrError):
        cdr.decode(msgtype, b'\x07\x07' + raw[2:])          # no CDR encapsulation
    with pytest.raises(KeyError):
        cdr.decode('sensor_msgs/msg/NavSatFix', raw)


def test_read_decoded_turns_a_bad_message_into_a_cdr_error():
    """read_decoded keeps cdr.decoder's check: a truncated or foreign message of a
    fixed type is a CdrError naming the type, as the decoder alone gives."""
    from types import SimpleNamespace as NS
    from reckf_ros.offline.bag_io import read_decoded
    ts, messages = edge_messages()
    good = {t: bytes(ts.serialize_cdr(m, t)) for t, m in reversed(messages)}
    conns = [NS(id=i, topic=f'/t{i}', msgtype=t) for i, t in enumerate(sorted(good))]

    class Reader:
        connections = conns

        def __init__(self, bad):
            self.bad = bad

        def messages(self, connections):
            for c in connections:
                yield c, 1, good[c.msgtype]
                yield c, 2, self.bad(good[c.msgtype])
    for bad in (lambda raw: raw[:len(raw) // 2], lambda raw: b'\x00\x01' + raw[2:7]):
        for c in conns:
            it = read_decoded(None, topics=[c.topic], reader=Reader(bad))
            topic, msgtype, _t, msg = next(it)
            same(msg, ts.deserialize_cdr(good[msgtype], msgtype))
            with pytest.raises(cdr.CdrError) as info:
                next(it)
            with pytest.raises(cdr.CdrError) as alone:
                cdr.decode(msgtype, bad(good[msgtype]))
            assert str(info.value) == str(alone.value)
