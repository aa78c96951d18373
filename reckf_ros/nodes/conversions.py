"""Messages to plain values, and into the estimators: the one adapter.

Duck-typed: it reads only field names (``header.stamp.sec``, ``name``,
``effort``, ``velocity``, ``position`` of the steering joints,
``linear_acceleration.x``/``.y``, ``angular_velocity``, ``twist.linear.x``,
``data``), so the same code takes rclpy messages in the nodes and rosbags
messages in ``evaluate``. No ROS import here.

Joints are matched by name, never by position. A message that lacks a
configured joint, whose array is shorter than ``name``, or that carries a
non-finite value is refused with a reason (counted by the estimator).
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

from ..estimators import Estimate
from .averaging import PeriodAverager


class InputError(ValueError):
    """An input message that cannot be used; ``reason`` is a short counter key."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


def stamp_seconds(stamp) -> float:
    """``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


_JOINT_INDEX: dict = {}       # (names, joints) -> positions of the joints in names
_JOINT_INDEX_MAX = 256        # distinct name lists remembered (a bag has one or two)


_LAST_INDEX: list = [None, None, None]   # names, joints, positions of the last lookup


def _joint_index(names, joints) -> tuple:
    last_names, last_joints, idx = _LAST_INDEX
    # the same names as last time (a stream repeats them): no key built per message
    if idx is not None and names == last_names and joints == last_joints:
        return idx
    idx = _joint_index_of(names, joints)
    _LAST_INDEX[:] = list(names), list(joints), idx
    return idx


def _joint_index_of(names, joints) -> tuple:
    key = (tuple(names), tuple(joints))
    idx = _JOINT_INDEX.get(key)
    if idx is None:
        names = key[0]
        try:
            idx = tuple(names.index(joint) for joint in key[1])
        except ValueError:
            missing = next(j for j in key[1] if j not in names)
            raise InputError('joint_missing', f'joint {missing!r} not in JointState.name '
                             f'{list(names)}') from None
        if len(_JOINT_INDEX) >= _JOINT_INDEX_MAX:
            _JOINT_INDEX.clear()
        _JOINT_INDEX[key] = idx
    return idx


def joint_values(msg, joints: Sequence[str], field: str) -> list[float]:
    """``msg.<field>[i]`` for each configured joint, found by name in ``msg.name``.

    The first joint of that name counts (as ``list.index``); the positions are
    remembered per list of names, since a bag repeats the same one.
    """
    names = msg.name
    values = getattr(msg, field)
    if len(values) < len(names):
        raise InputError(f'{field}_array_short',
                         f'JointState.{field} has {len(values)} entries for {len(names)} names')
    out = [float(values[i]) for i in _joint_index(names, joints)]
    if not math.isfinite(sum(out)):       # one check; the loop only to name the joint
        for joint, value in zip(joints, out):
            if not math.isfinite(value):
                raise InputError(f'{field}_non_finite', f'{field} of {joint!r} is {value}')
    return out


def _provided(msg, covariance: str) -> bool:
    """REP-145: a field whose covariance[0] is -1 (any negative) is not provided."""
    cov = getattr(msg, covariance, None)
    return cov is not None and len(cov) > 0 and cov[0] >= 0.0


class MessageFeeder:
    """Feeds one estimator from messages; the nodes and ``evaluate`` both use it.

    ``t`` (s), when given, is the message's stamp already read (the nodes read
    it once, for the order of the inputs). Each method returns what the estimator returned (``add_imu``: the
    ``Estimate``, or ``None`` for the CG before its first mass), or raises
    :class:`InputError` after counting the refusal in the estimator.
    """

    def __init__(self, estimator):
        self.estimator = estimator
        self._averager: Optional[PeriodAverager] = None
        self._adders = {name: getattr(estimator, 'add_' + name) for name in (
            'wheel_torque', 'wheel_speed', 'steering', 'pitch_rate', 'yaw_rate',
            'lateral_accel')}

    def _averaging(self) -> Optional[PeriodAverager]:
        """The period averager of ``filter_rate`` (None: every IMU message updates);
        made anew when the rate changes."""
        rate = self.estimator.cfg.filter_rate
        avg = self._averager
        if avg is None or avg.rate != rate:
            avg = self._averager = PeriodAverager(rate) if rate > 0.0 else None
        return avg

    @property
    def joints(self) -> Sequence[str]:
        return self.estimator.params['wheel_joints']

    def _refuse(self, err: InputError):
        self.estimator.reject(err.reason)
        raise err

    def _wheel_sample(self, msg, field: str, t: Optional[float]) -> tuple:
        """(t, the four wheels' ``field`` in joint order) of a joint_states message;
        ``t`` None: its stamp. A refusal raises InputError, counted with the wheel
        inputs (which two estimators of a replay may share)."""
        try:
            values = joint_values(msg, self.joints, field)
        except InputError as err:
            self.estimator.reject_wheels(err.reason)
            raise
        return (stamp_seconds(msg.header.stamp) if t is None else t), values

    def wheel_torque(self, msg, t: Optional[float] = None) -> bool:
        # len(), not truth: rosbags gives numpy arrays, whose truth is ambiguous
        if len(msg.effort) == 0:
            return False     # a joint_states message without efforts: not for us
        t, values = self._wheel_sample(msg, 'effort', t)
        avg = self._averaging()
        if avg is not None:
            avg.add('wheel_torque', t, values)
            return True
        return self.estimator.add_wheel_torque(t, values)

    def wheel_speed(self, msg, t: Optional[float] = None) -> bool:
        if len(msg.velocity) == 0:
            return False
        t, values = self._wheel_sample(msg, 'velocity', t)
        steering = self.estimator.cfg.steering_joints
        angles = self._steering(msg, steering) if steering else None
        avg = self._averaging()
        if avg is not None:
            if angles is not None:
                avg.add('steering', t, angles)
            avg.add('wheel_speed', t, values)
            return True
        if angles is not None:
            self.estimator.add_steering(t, angles)
        return self.estimator.add_wheel_speed(t, values)

    def _steering(self, msg, joints) -> Optional[list]:
        # a message without the steering joints still carries good wheel speeds:
        # counted (rejected.steering_<reason>), not refused
        try:
            return joint_values(msg, joints, 'position')
        except InputError as err:
            self.estimator.reject(f'steering_{err.reason}')
            return None

    def imu(self, msg, t: Optional[float] = None) -> Optional[Estimate]:
        """The estimate after this IMU message; with ``filter_rate`` set, only for
        the message that closes a period (None for the others)."""
        if t is None:
            t = stamp_seconds(msg.header.stamp)
        side = []                                  # the IMU's other fields, where provided
        if _provided(msg, 'angular_velocity_covariance'):
            w = msg.angular_velocity
            side += (('pitch_rate', float(w.y)), ('yaw_rate', float(w.z)))
        if _provided(msg, 'linear_acceleration_covariance'):
            side.append(('lateral_accel', float(msg.linear_acceleration.y)))
        a_x = float(msg.linear_acceleration.x)
        avg = self._averaging()
        est, adders = self.estimator, self._adders
        if avg is None or not math.isfinite(a_x):     # a bad sample: refused, answered now
            for name, value in side:
                adders[name](t, value)
            return est.add_imu(t, a_x)
        for name, value in side:
            avg.add(name, t, (value,))
        if not avg.add_imu(t, (a_x,)):
            return None
        for name in ('wheel_torque', 'steering', 'wheel_speed'):
            mean = avg.take(name)
            if mean is not None:
                adders[name](*mean)
        for name in ('pitch_rate', 'yaw_rate', 'lateral_accel'):
            mean = avg.take(name)
            if mean is not None:
                adders[name](mean[0], mean[1][0])
        t_imu, (a_mean,) = avg.take('imu')
        return est.add_imu(t_imu, a_mean)

    def velocity(self, msg, t: Optional[float] = None) -> bool:
        if t is None:
            t = stamp_seconds(msg.header.stamp)
        ok = self.estimator.add_velocity(t, float(msg.twist.linear.x))
        if not ok:
            raise InputError('velocity_non_finite', 'velocity is not finite')
        return ok

    def mass(self, msg, t: float = math.nan) -> bool:
        ok = self.estimator.add_mass(t, float(msg.data))
        if not ok:
            raise InputError('mass_invalid', f'mass {msg.data} is not a positive finite number')
        return ok

    def mass_stddev(self, msg, t: float = math.nan) -> bool:
        ok = self.estimator.add_mass_stddev(t, float(msg.data))
        if not ok:
            raise InputError('mass_stddev_invalid',
                             f'mass stddev {msg.data} is not a finite number >= 0')
        return ok


__all__ = ['InputError', 'MessageFeeder', 'joint_values', 'stamp_seconds']
