"""Offline driver: a logged message stream through the estimators, as the nodes run them.

``replay(messages, mass_params, cg_params, algorithm)`` builds one
:class:`~reckf_ros.estimators.MassEstimator` and one
:class:`~reckf_ros.estimators.CGEstimator`, each behind its own
:class:`~reckf_ros.conversions.MessageFeeder` (the adapter the nodes use), and
feeds them ``(topic, t_ns, msg)`` tuples in log-time order:

- ``/wheel_torque``, ``/wheel_speed``, ``/velocity`` go to both estimators
  (a ``/joint_states`` topic carrying effort and velocity goes to both
  JointState inputs, as a remapped node would see it);
- on each ``/imu`` the mass feeder runs first; its estimate goes to the CG
  estimator (``add_mass``, as cg_node receives mass_node's output), then the
  CG feeder runs;
- ``/ground_truth/mass`` and ``/ground_truth/front_axle_distance`` are
  recorded, never shown to the estimators.

An input the adapter refuses (:class:`~reckf_ros.conversions.InputError`) is
already counted by the estimator; the replay goes on. Messages are duck-typed:
rosbags-deserialized messages and simple namespaces work alike. No ROS import.

The node tests compare the nodes' published output with this driver, so it
stays small: no filtering, no reordering, no smoothing.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional

import numpy as np

from .conversions import InputError, MessageFeeder, joint_values
from .estimators import CGEstimator, MassEstimator

TRUTH_MASS = '/ground_truth/mass'
TRUTH_A = '/ground_truth/front_axle_distance'

#: topic -> the feeder inputs it drives (relative names get a leading slash)
DEFAULT_ROUTES: dict[str, tuple[str, ...]] = {
    '/wheel_torque': ('wheel_torque',),
    '/wheel_speed': ('wheel_speed',),
    '/joint_states': ('wheel_torque', 'wheel_speed'),
    '/imu': ('imu',),
    '/velocity': ('velocity',),
}

#: the topics a replay reads (for a bag reader's ``topics=`` filter)
TOPICS = tuple(DEFAULT_ROUTES) + (TRUTH_MASS, TRUTH_A)


class Trace:
    """One estimator's output, one row per estimate (one per IMU sample).

    Columns after :meth:`finish` (numpy arrays of equal length N):
    ``t`` (s, the IMU stamp), ``value``, ``stddev``, ``updated`` (bool),
    ``skipped`` (object: reason or None), ``innovation`` (N, m; NaN where no
    update), ``a_x`` (the IMU's specific force) and ``extra[key]`` (float,
    NaN where the estimator did not report the key).
    """

    def __init__(self, m: int):
        self.m = m
        self._rows: list = []
        self._extra: list = []
        self.extra: dict[str, np.ndarray] = {}

    def add(self, est, a_x: float) -> None:
        self._rows.append((est.t, est.value, est.stddev, est.updated, est.skipped,
                           est.innovation, a_x))
        self._extra.append(est.extra)

    def __len__(self) -> int:
        return len(self.t) if hasattr(self, 't') else len(self._rows)

    def finish(self) -> 'Trace':
        rows = self._rows
        n = len(rows)
        self.t = np.array([r[0] for r in rows], dtype=float)
        self.value = np.array([r[1] for r in rows], dtype=float)
        self.stddev = np.array([r[2] for r in rows], dtype=float)
        self.updated = np.array([r[3] for r in rows], dtype=bool)
        self.skipped = np.array([r[4] for r in rows], dtype=object)
        self.a_x = np.array([r[6] for r in rows], dtype=float)
        self.innovation = np.full((n, self.m), np.nan)
        for i, r in enumerate(rows):
            if r[5] is not None:
                self.innovation[i] = np.asarray(r[5], dtype=float).reshape(-1)[:self.m]
        keys = sorted({k for e in self._extra for k in e})
        self.extra = {k: np.array([float(e.get(k, np.nan)) for e in self._extra])
                      for k in keys}
        self._rows, self._extra = [], []
        return self


@dataclass
class ReplayResult:
    """What a replay produced: both traces, the truth, the recorded inputs."""

    algorithm: str
    mass: Trace
    cg: Trace
    mass_estimator: MassEstimator
    cg_estimator: CGEstimator
    t0: Optional[float] = None            # log time of the first message, s
    t_end: Optional[float] = None         # log time of the last message, s
    messages: int = 0
    imu_samples: int = 0
    input_errors: int = 0                 # InputError raised by the feeders
    truth: dict = field(default_factory=dict)   # topic -> (t array, value array)
    inputs: dict = field(default_factory=dict)  # when record_inputs: see replay()

    def truth_at(self, topic: str, t) -> np.ndarray:
        """Ground truth in force at each ``t`` (see :func:`truth_at`)."""
        tt, vv = self.truth.get(topic, (np.empty(0), np.empty(0)))
        return truth_at(tt, vv, t)


def truth_at(t_truth, v_truth, t) -> np.ndarray:
    """The last truth sample at or before each ``t``; the first one before it starts.

    NaN everywhere when there is no truth sample at all.
    """
    t = np.asarray(t, dtype=float)
    t_truth = np.asarray(t_truth, dtype=float)
    v_truth = np.asarray(v_truth, dtype=float)
    if t_truth.size == 0:
        return np.full(t.shape, np.nan)
    i = np.searchsorted(t_truth, t, side='right') - 1
    return v_truth[np.clip(i, 0, t_truth.size - 1)]


def _normalise(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def replay(messages: Iterable, mass_params: Optional[Mapping[str, Any]] = None,
           cg_params: Optional[Mapping[str, Any]] = None,
           algorithm: Optional[str] = None, routes: Optional[Mapping] = None,
           record_inputs: bool = False) -> ReplayResult:
    """Run the estimator pair over ``(topic, t_ns, msg)`` tuples in log-time order.

    ``mass_params``/``cg_params`` are the nodes' parameter dicts (validated by
    the estimators); ``algorithm`` (``'reckf'``/``'ckf'``), when given,
    overrides theirs for both. ``routes`` maps topic names to feeder inputs
    (default :data:`DEFAULT_ROUTES`). With ``record_inputs`` the result's
    ``inputs`` holds the raw signals for plotting: ``'velocity'`` (N, 2) of
    (t, v); ``'wheel_torque'``/``'wheel_speed'`` (N, 5) of (t, FL, FR, RL, RR).
    """
    mass_params = dict(mass_params or {})
    cg_params = dict(cg_params or {})
    if algorithm is not None:
        mass_params['algorithm'] = cg_params['algorithm'] = algorithm
    mass_est = MassEstimator(mass_params)
    cg_est = CGEstimator(cg_params)
    feeders = (MessageFeeder(mass_est), MessageFeeder(cg_est))
    mass_feed, cg_feed = feeders
    route = {_normalise(k): v for k, v in (routes or DEFAULT_ROUTES).items()}
    mass_trace, cg_trace = Trace(1), Trace(2)
    truth: dict[str, tuple[list, list]] = {TRUTH_MASS: ([], []), TRUTH_A: ([], [])}
    inputs: dict[str, list] = {'velocity': [], 'wheel_torque': [], 'wheel_speed': []}
    joints = mass_est.params['wheel_joints']
    result = ReplayResult(mass_est.algorithm, mass_trace, cg_trace, mass_est, cg_est)
    first_ns = last_ns = None
    count = imu_count = errors = 0

    for topic, t_ns, msg in messages:
        count += 1
        if first_ns is None:
            first_ns = t_ns
        last_ns = t_ns
        topic = _normalise(topic)
        kinds = route.get(topic)
        if kinds is None:
            series = truth.get(topic)
            if series is not None:
                series[0].append(t_ns * 1e-9)
                series[1].append(float(msg.data))
            continue
        for kind in kinds:
            if kind == 'imu':
                imu_count += 1
                a_x = float(msg.linear_acceleration.x)
                est = mass_feed.imu(msg)
                mass_trace.add(est, a_x)
                cg_est.add_mass(est.t, est.value)
                cg_out = cg_feed.imu(msg)
                if cg_out is not None:
                    cg_trace.add(cg_out, a_x)
                continue
            for feeder in feeders:
                try:
                    getattr(feeder, kind)(msg)
                except InputError:
                    errors += 1        # counted by the estimator already
            if record_inputs:
                _record(inputs, kind, msg, joints)

    result.t0 = None if first_ns is None else first_ns * 1e-9
    result.t_end = None if last_ns is None else last_ns * 1e-9
    result.messages, result.imu_samples, result.input_errors = count, imu_count, errors
    mass_trace.finish()
    cg_trace.finish()
    result.truth = {k: (np.array(t, dtype=float), np.array(v, dtype=float))
                    for k, (t, v) in truth.items()}
    if record_inputs:
        result.inputs = {k: np.array(v, dtype=float).reshape(-1, 2 if k == 'velocity' else 5)
                         for k, v in inputs.items()}
    return result


def _record(inputs: dict, kind: str, msg, joints) -> None:
    """Keep a raw input for the plots (the estimators get it through the feeders)."""
    stamp = msg.header.stamp
    t = stamp.sec + stamp.nanosec * 1e-9
    try:
        if kind == 'velocity':
            inputs['velocity'].append((t, float(msg.twist.linear.x)))
        elif kind == 'wheel_torque' and len(msg.effort):
            inputs['wheel_torque'].append((t, *joint_values(msg, joints, 'effort')))
        elif kind == 'wheel_speed' and len(msg.velocity):
            inputs['wheel_speed'].append((t, *joint_values(msg, joints, 'velocity')))
    except InputError:
        pass
