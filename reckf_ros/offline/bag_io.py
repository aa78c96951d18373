"""rosbag2 writing and reading with the pure-Python ``rosbags`` library (no ROS).

Writing: :func:`write_bag` turns :func:`reckf_ros.sim.sensors.sample` output
into a rosbag2 directory (sqlite3 by default, or mcap) with the spec's
topics, every header stamp equal to the log time. A given input always gives
the same bytes: stamps are integers, the message order is fixed (time, then
topic order), nothing wall-clock or random goes into the files.

Reading (used by evaluate, play_bag and the tests):

* :func:`read_messages` -> ``(topic, msgtype, t_ns, msg)``, deserialized by rosbags,
* :func:`read_decoded` -> the same, the spec's fixed types decoded straight
  from their CDR bytes (:mod:`reckf_ros.offline.cdr`; what evaluate and estimate read),
* :func:`read_raw` -> ``(topic, msgtype, t_ns, cdr_bytes)``,
* :func:`topic_types` -> ``{topic: msgtype}``,

all in log-time order; ``topics`` filters by name, with or without the
leading slash.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Iterator, Optional

import numpy as np

from reckf_ros.parameters import DEFAULT_WHEEL_JOINTS

#: topic (absolute, as stored) -> message type, in the fixed write order
BAG_TOPICS = {
    '/imu': 'sensor_msgs/msg/Imu',
    '/wheel_torque': 'sensor_msgs/msg/JointState',
    '/wheel_speed': 'sensor_msgs/msg/JointState',
    '/velocity': 'geometry_msgs/msg/TwistStamped',
    '/ground_truth/mass': 'std_msgs/msg/Float64',
    '/ground_truth/front_axle_distance': 'std_msgs/msg/Float64',
    '/ground_truth/cg_height': 'std_msgs/msg/Float64',
}
#: ground-truth topics (a samples dict without one, as older callers build, omits it)
TRUTH_TOPICS = ('ground_truth/mass', 'ground_truth/front_axle_distance',
                'ground_truth/cg_height')
FRAME_ID = 'base_link'
STORAGES = ('sqlite3', 'mcap')
BAG_VERSION = 9

_TYPESTORE = None


def typestore():
    """The ROS 2 Jazzy typestore (cached)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


#: the output bags' message types (``estimate``), as their .msg definitions
OUTPUT_MSGS = {
    'builtin_interfaces/msg/Time': 'int32 sec\nuint32 nanosec\n',
    'std_msgs/msg/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    'std_msgs/msg/Float64': 'float64 data\n',
    'diagnostic_msgs/msg/KeyValue': 'string key\nstring value\n',
    'diagnostic_msgs/msg/DiagnosticStatus': (
        'byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n'
        'string message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n'),
    'diagnostic_msgs/msg/DiagnosticArray': (
        'std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n'),
}

_OUTPUT_TYPESTORE = None


def output_typestore():
    """A typestore of :data:`OUTPUT_MSGS` alone (cached), for writing ``estimate``'s bags.

    Building the Jazzy store imports every ROS 2 distribution's types (~0.1 s
    of CPU per process, the cost of a short bag's estimation); these six
    definitions give the same message definitions and RIHS01 type hashes in
    the written bag (``test/test_output_typestore.py`` compares them).
    """
    global _OUTPUT_TYPESTORE
    if _OUTPUT_TYPESTORE is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        ts = get_typestore(Stores.EMPTY)
        types = {}
        for name, text in OUTPUT_MSGS.items():
            types.update(get_types_from_msg(text, name))
        ts.register(types)
        _OUTPUT_TYPESTORE = ts
    return _OUTPUT_TYPESTORE


def _abs(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


# ----------------------------------------------------------------- writing
class _Builder:
    """Message constructors for the bag's types."""

    def __init__(self, joints):
        ts = typestore()
        t = ts.types
        self.ts = ts
        self.Time, self.Header = t['builtin_interfaces/msg/Time'], t['std_msgs/msg/Header']
        self.JointState, self.Imu = t['sensor_msgs/msg/JointState'], t['sensor_msgs/msg/Imu']
        self.Quat, self.Vec3 = t['geometry_msgs/msg/Quaternion'], t['geometry_msgs/msg/Vector3']
        self.Twist, self.TwistStamped = (t['geometry_msgs/msg/Twist'],
                                         t['geometry_msgs/msg/TwistStamped'])
        self.Float64 = t['std_msgs/msg/Float64']
        self.joints = list(joints)
        self.empty = np.zeros(0, dtype=np.float64)

    def header(self, t_ns: int, frame: str = FRAME_ID):
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        return self.Header(stamp=self.Time(sec=sec, nanosec=nsec), frame_id=frame)

    def imu(self, t_ns, ax, ay, az, gyro=None, gyro_var=None):
        """Without ``gyro`` the angular velocity is marked absent (covariance[0] = -1);
        with it (rad/s, x y z) its covariance is diag(gyro_var)."""
        unknown = np.zeros(9, dtype=np.float64)
        absent = unknown.copy()
        absent[0] = -1.0          # REP-145/Imu.msg: field not provided
        if gyro is None:
            w, w_cov = self.Vec3(x=0.0, y=0.0, z=0.0), absent.copy()
        else:
            w = self.Vec3(x=float(gyro[0]), y=float(gyro[1]), z=float(gyro[2]))
            w_cov = np.diag(np.full(3, float(gyro_var))).ravel()
        return self.Imu(header=self.header(t_ns),
                        orientation=self.Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                        orientation_covariance=absent,
                        angular_velocity=w,
                        angular_velocity_covariance=w_cov,
                        linear_acceleration=self.Vec3(x=float(ax), y=float(ay), z=float(az)),
                        linear_acceleration_covariance=unknown)   # all zero: unknown

    def joint_state(self, t_ns, velocity=None, effort=None, position=None, extra=None):
        """``extra``: joint names after the wheels (a steered vehicle's steering joints)."""
        arr = lambda a: self.empty if a is None else np.asarray(a, dtype=np.float64)
        names = list(self.joints) if extra is None else list(self.joints) + list(extra)
        return self.JointState(header=self.header(t_ns, ''), name=names,
                               position=arr(position), velocity=arr(velocity),
                               effort=arr(effort))

    def twist(self, t_ns, vx):
        z = self.Vec3(x=0.0, y=0.0, z=0.0)
        return self.TwistStamped(header=self.header(t_ns), twist=self.Twist(
            linear=self.Vec3(x=float(vx), y=0.0, z=0.0), angular=z))

    def float64(self, value):
        return self.Float64(data=float(value))


def build_messages(samples: dict, joints=DEFAULT_WHEEL_JOINTS) -> list[tuple[str, int, object]]:
    """``[(topic, t_ns, msg)]`` in write order (log time, then the BAG_TOPICS order)."""
    b = _Builder(joints)
    rows = []
    order = {t: i for i, t in enumerate(BAG_TOPICS)}

    def add(topic, t_ns, msg):
        rows.append((int(t_ns), order[topic], topic, msg))

    s = samples['imu']
    gyro = s.get('gyro')
    for i, t in enumerate(s['t_ns']):
        add('/imu', t, b.imu(t, s['ax'][i], s['ay'][i], s['az'][i],
                             None if gyro is None else gyro[i], s.get('gyro_var')))
    s = samples['wheel_torque']
    for i, t in enumerate(s['t_ns']):
        add('/wheel_torque', t, b.joint_state(t, effort=s['effort'][i]))
    s = samples['wheel_speed']
    if 'position' in s:       # steering joints after the wheels, with positions
        for i, t in enumerate(s['t_ns']):
            add('/wheel_speed', t, b.joint_state(t, velocity=s['velocity'][i],
                                                 position=s['position'][i],
                                                 extra=s['extra_joints']))
    else:
        for i, t in enumerate(s['t_ns']):
            add('/wheel_speed', t, b.joint_state(t, velocity=s['velocity'][i]))
    s = samples['velocity']
    for i, t in enumerate(s['t_ns']):
        add('/velocity', t, b.twist(t, s['vx'][i]))
    for name in (n for n in TRUTH_TOPICS if n in samples):
        s = samples[name]
        for i, t in enumerate(s['t_ns']):
            add('/' + name, t, b.float64(s['data'][i]))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [(topic, t, msg) for t, _, topic, msg in rows]


def write_bag(path, samples: dict, storage: str = 'sqlite3',
              joints=DEFAULT_WHEEL_JOINTS, version: int = BAG_VERSION) -> Path:
    """Write ``samples`` as a rosbag2 directory at ``path`` (must not exist)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    if storage not in STORAGES:
        raise ValueError(f'storage must be one of {STORAGES}, got {storage!r}')
    path = Path(path)
    ts = typestore()
    plugin = StoragePlugin.SQLITE3 if storage == 'sqlite3' else StoragePlugin.MCAP
    messages = build_messages(samples, joints)
    with Writer(path, version=version, storage_plugin=plugin) as writer:
        present = {topic for topic, _, _ in messages}
        conns = {topic: writer.add_connection(topic, msgtype, typestore=ts)
                 for topic, msgtype in BAG_TOPICS.items() if topic in present}
        for topic, t_ns, msg in messages:
            writer.write(conns[topic], t_ns, ts.serialize_cdr(msg, BAG_TOPICS[topic]))
    return path


# ----------------------------------------------------------------- reading
def _open(bag_dir):
    from rosbags.rosbag2 import Reader
    return Reader(Path(bag_dir))


def _selected(reader, topics: Iterable[str] | None):
    if topics is None:
        return list(reader.connections)
    wanted = {_abs(t) for t in ([topics] if isinstance(topics, str) else topics)}
    return [c for c in reader.connections if c.topic in wanted]


def topic_types(bag_dir) -> dict[str, str]:
    """``{topic: msgtype}`` of a bag."""
    with _open(bag_dir) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def message_counts(bag_dir) -> dict[str, int]:
    """``{topic: message count}`` from the bag's metadata."""
    with _open(bag_dir) as reader:
        out: dict[str, int] = {}
        for c in reader.connections:
            out[c.topic] = out.get(c.topic, 0) + c.msgcount
        return out


def read_raw(bag_dir, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """``(topic, msgtype, t_ns, raw CDR bytes)`` in log-time order."""
    with _open(bag_dir) as reader:
        conns = _selected(reader, topics)
        if not conns:
            return
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, int(t_ns), bytes(raw)


def _ensure_types(ts, connections) -> None:
    """Register message types the Jazzy store lacks from the bag's own definitions."""
    from rosbags.typesys import get_types_from_idl, get_types_from_msg
    missing = {}
    for c in connections:
        if c.msgtype in ts.types or c.msgdef is None or not c.msgdef.data:
            continue
        fmt = getattr(c.msgdef.format, 'name', str(c.msgdef.format)).upper()
        try:
            if 'IDL' in fmt:
                missing.update(get_types_from_idl(c.msgdef.data))
            else:
                missing.update(get_types_from_msg(c.msgdef.data, c.msgtype))
        except Exception:   # noqa: BLE001 - an unparsable definition stays unknown
            continue
    if missing:
        try:
            ts.register(missing)
        except Exception:   # noqa: BLE001 - best effort; deserialize_cdr will say what fails
            pass


def read_messages(bag_dir, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, int, object]]:
    """``(topic, msgtype, t_ns, msg)`` in log-time order, messages deserialized."""
    ts = typestore()
    with _open(bag_dir) as reader:
        conns = _selected(reader, topics)
        if not conns:
            return
        _ensure_types(ts, conns)
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, int(t_ns), ts.deserialize_cdr(raw, conn.msgtype)


def read_decoded(bag_dir, topics: Iterable[str] | None = None, reader=None
                 ) -> Iterator[tuple[str, str, int, object]]:
    """As :func:`read_messages`, the fixed types through :mod:`reckf_ros.offline.cdr`.

    A type without a straight decoder falls back to rosbags. Streams: one
    message in memory at a time (rosbags reads the storage in pages/chunks).
    ``reader``: an already open rosbags ``Reader`` of the bag to read from
    (it stays open; opening one parses the metadata, ~0.05 s), else the bag
    is opened and closed here.
    """
    from .cdr import decoder
    own = reader is None
    if own:
        reader = _open(bag_dir)
        reader.open()
    try:
        conns = _selected(reader, topics)
        if not conns:
            return
        ts = None
        decoders = {}
        for c in conns:
            fn = decoder(c.msgtype)
            if fn is None:
                if ts is None:
                    ts = typestore()
                    _ensure_types(ts, conns)
                fn = (lambda raw, _t=c.msgtype: ts.deserialize_cdr(raw, _t))
            decoders[c.id] = (c.topic, c.msgtype, fn)
        for conn, t_ns, raw in reader.messages(connections=conns):
            topic, msgtype, fn = decoders[conn.id]
            yield topic, msgtype, t_ns, fn(raw)
    finally:
        if own:
            reader.close()


def stamp_ns(msg) -> int | None:
    """``header.stamp`` of a message in ns (None without a header)."""
    h = getattr(msg, 'header', None)
    if h is None:
        return None
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


def bag_messages(bag, topics: Optional[Iterable[str]] = None) -> Iterator[tuple]:
    """``(topic, t_ns, msg)`` of a rosbag2 directory, in log-time order.

    ``topics`` defaults to those a replay reads
    (:data:`reckf_ros.offline.replay.TOPICS`).

    The spec's fixed types are decoded straight from CDR
    (:func:`reckf_ros.offline.bag_io.read_decoded`, checked equal to rosbags).
    """
    if topics is None:
        from .replay import TOPICS as topics
    for topic, _msgtype, t_ns, msg in read_decoded(str(bag), topics=list(topics)):
        yield topic, t_ns, msg
