"""Offline driver: a logged message stream through the estimators, as the nodes run them.

``replay(messages, mass_params, cg_params, algorithm)`` builds one
:class:`~reckf_ros.estimators.MassEstimator` and one
:class:`~reckf_ros.estimators.CGEstimator`, each behind its own
:class:`~reckf_ros.nodes.conversions.MessageFeeder` (the adapter the nodes use), and
feeds them ``(topic, t_ns, msg)`` tuples in log-time order:

- ``/wheel_torque``, ``/wheel_speed``, ``/velocity`` go to both estimators
  (a ``/joint_states`` topic carrying effort and velocity goes to both
  JointState inputs, as a remapped node would see it); when the two
  estimators condition the wheels alike they share one
  :class:`~reckf_ros.estimators.wheels.WheelInputs`, and a wheel message
  goes through the first feeder only (the same numbers, computed once; a
  refusal counts for both);
- on each ``/imu`` both feeders run, the mass's first; the mass estimate then
  goes to the CG estimator (``add_mass``, ``add_mass_stddev``): the CG's
  sample (period) k uses the mass of k − 1, as live, where both nodes take the
  IMU message at once and mass_node's answer to it reaches cg_node after
  cg_node has taken the message (with equal ``reorder_window`` s both nodes
  release it at the same moment); the CG's first sample has no mass yet;
- ``/ground_truth/mass``, ``/ground_truth/front_axle_distance`` and
  ``/ground_truth/cg_height`` are recorded, never shown to the estimators.

After each IMU sample the CG trace also records the CG estimator's
``height`` and ``height_stddev`` (the estimator object's own properties), and
``on_imu``, when given, receives ``(imu msg, mass Estimate or None, CG
Estimate or None, height, height_stddev)``: ``estimate`` streams its outputs from there with
``keep_traces=False``, so its memory does not grow with the bag.

An input the adapter refuses (:class:`~reckf_ros.nodes.conversions.InputError`) is
already counted by the estimator; the replay goes on. Any other exception
from an estimator is handled as the nodes' callback guard does: counted as
``<input>_exception``, no output for that message, kept in
``ReplayResult.exceptions``. Messages are duck-typed:
rosbags-deserialized messages and simple namespaces work alike. No ROS import.

The node tests compare the nodes' published output with this driver, so it
stays small: no filtering, no reordering, no smoothing.
"""
from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional

import numpy as np

from ..nodes.conversions import InputError, MessageFeeder, joint_values
from ..estimators import CGEstimator, MassEstimator

TRUTH_MASS = '/ground_truth/mass'
TRUTH_A = '/ground_truth/front_axle_distance'
TRUTH_H = '/ground_truth/cg_height'
TRUTHS = (TRUTH_MASS, TRUTH_A, TRUTH_H)

#: topic -> the feeder inputs it drives (relative names get a leading slash)
DEFAULT_ROUTES: dict[str, tuple[str, ...]] = {
    '/wheel_torque': ('wheel_torque',),
    '/wheel_speed': ('wheel_speed',),
    '/joint_states': ('wheel_torque', 'wheel_speed'),
    '/imu': ('imu',),
    '/velocity': ('velocity',),
}

_WHEEL_KINDS = ('wheel_torque', 'wheel_speed')

#: the topics a replay reads (for a bag reader's ``topics=`` filter)
TOPICS = tuple(DEFAULT_ROUTES) + TRUTHS


class Trace:
    """One estimator's output, one row per estimate (one per IMU sample).

    Columns after :meth:`finish` (numpy arrays of equal length N):
    ``t`` (s, the IMU stamp), ``value``, ``stddev``, ``updated`` (bool),
    ``skipped`` (object: reason or None), ``innovation`` (N, m; NaN where no
    update), ``a_x`` (the IMU's specific force), ``height`` (the CG
    estimator's height for the CG trace, NaN for the mass), ``height_stddev`` (its
    standard deviation, likewise) and ``extra[key]`` (float,
    NaN where the estimator did not report the key). Stored column-wise in
    ``array('d')`` while recording (about 8 bytes per number; a 1 h bag at
    100 Hz stays in tens of MB).
    """

    def __init__(self, m: int):
        self.m = m
        self.n = 0
        self._nan_row = [math.nan] * m
        self._t, self._value, self._stddev = array('d'), array('d'), array('d')
        self._a_x, self._innov, self._height = array('d'), array('d'), array('d')
        self._height_sd = array('d')
        self._updated = array('b')
        self._skipped: list = []
        self._extra: dict[str, array] = {}
        self.extra: dict[str, np.ndarray] = {}
        self._done = False

    def add(self, est, a_x: float, height: float = math.nan,
            height_stddev: float = math.nan) -> None:
        self._height.append(height)
        self._height_sd.append(height_stddev)
        self._t.append(est.t)
        self._value.append(est.value)
        self._stddev.append(est.stddev)
        self._updated.append(bool(est.updated))
        self._skipped.append(est.skipped)
        self._a_x.append(a_x)
        y = est.innovation
        if y is None:
            self._innov.extend(self._nan_row)
        else:
            y = list(y) if y.__class__ is tuple else np.ravel(y).tolist()
            self._innov.extend(y if len(y) == self.m else (y + self._nan_row)[:self.m])
        cols = self._extra
        for key, value in est.extra.items():
            col = cols.get(key)
            if col is None:
                col = cols[key] = array('d', [math.nan]) * self.n
            col.append(float(value))
        self.n += 1
        if len(cols) != len(est.extra):          # some keys not reported this time
            for col in cols.values():
                if len(col) < self.n:
                    col.append(math.nan)

    def __len__(self) -> int:
        return self.n

    def finish(self) -> 'Trace':
        if self._done:
            return self
        self.t = np.frombuffer(self._t, dtype=float).copy()
        self.value = np.frombuffer(self._value, dtype=float).copy()
        self.stddev = np.frombuffer(self._stddev, dtype=float).copy()
        self.a_x = np.frombuffer(self._a_x, dtype=float).copy()
        self.height = np.frombuffer(self._height, dtype=float).copy()
        self.height_stddev = np.frombuffer(self._height_sd, dtype=float).copy()
        self.updated = np.frombuffer(self._updated, dtype=np.int8).astype(bool)
        self.skipped = np.empty(self.n, dtype=object)
        self.skipped[:] = self._skipped
        self.innovation = np.frombuffer(self._innov, dtype=float).copy().reshape(self.n, self.m)
        self.extra = {k: np.frombuffer(c, dtype=float).copy() for k, c in sorted(self._extra.items())}
        self._t = self._value = self._stddev = self._a_x = self._innov = self._height = self._height_sd = None
        self._updated, self._skipped, self._extra = None, None, {}
        self._done = True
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
    exceptions: list = field(default_factory=list)  # (node, input, repr) of other errors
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


def _seconds(t_ns: int) -> float:
    # as conversions.stamp_seconds computes a stamp (sec + nanosec 1e-9), so a
    # log time and an equal header stamp compare equal
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return sec + nsec * 1e-9


def _normalise(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


class Replay:
    """The estimator pair of one algorithm, fed one message at a time.

    ``feed(topic, t_ns, msg)`` for each message in log-time order, then
    ``finish()`` for the :class:`ReplayResult`. Several ``Replay`` objects can
    share one pass over a bag (``evaluate --algorithm both`` reads it once);
    they only read the messages. :func:`replay` is the one-call form.
    ``estimators`` = (mass class, CG class): the pair to build, by default the
    nodes' (``evaluate --paper`` passes the paper-mode pair,
    :mod:`reckf_ros.estimators.paper`).
    """

    def __init__(self, mass_params: Optional[Mapping[str, Any]] = None,
                 cg_params: Optional[Mapping[str, Any]] = None,
                 algorithm: Optional[str] = None, routes: Optional[Mapping] = None,
                 record_inputs: bool = False, keep_traces: bool = True, on_imu=None,
                 estimators: tuple = (MassEstimator, CGEstimator)):
        mass_params = dict(mass_params or {})
        cg_params = dict(cg_params or {})
        if algorithm is not None:
            mass_params['algorithm'] = cg_params['algorithm'] = algorithm
        mass_class, cg_class = estimators
        self.mass_estimator = mass_class(mass_params)
        self.cg_estimator = cg_class(cg_params)
        # one WheelInputs for both when they condition the wheels alike: fed once
        self.cg_estimator.share_wheels_with(self.mass_estimator)
        self.mass_feeder = MessageFeeder(self.mass_estimator)
        self.cg_feeder = MessageFeeder(self.cg_estimator)
        self.feeders = (self.mass_feeder, self.cg_feeder)
        self.routes = {_normalise(k): v for k, v in (routes or DEFAULT_ROUTES).items()}
        self.record_inputs = record_inputs
        self.keep_traces = keep_traces
        self.on_imu = on_imu
        self.mass_trace, self.cg_trace = Trace(1), Trace(2)
        self.truth: dict[str, tuple[list, list]] = {t: ([], []) for t in TRUTHS}
        self.inputs: dict[str, list] = {'velocity': [], 'wheel_torque': [], 'wheel_speed': []}
        self.joints = self.mass_estimator.params['wheel_joints']
        self.first_ns = self.last_ns = None
        self.count = self.imu_count = self.errors = 0
        self.failures: list = []
        self._steps: dict = {}           # topic as logged -> its plan (see _plan)

    def feed(self, topic: str, t_ns: int, msg) -> None:
        """One logged message: to the feeders (inputs) or the truth record."""
        self.count += 1
        if self.first_ns is None:
            self.first_ns = t_ns
        self.last_ns = t_ns
        steps = self._steps.get(topic)
        if steps is None:
            steps = self._steps[topic] = self._plan(topic)
        if steps.__class__ is tuple:
            for kind, methods, of_wheels in steps:
                if methods is None:
                    self._imu(msg)
                    continue
                fed = None
                for feeder, method in methods:      # _guarded, inlined (hot path)
                    if of_wheels:
                        wheels = feeder.estimator.wheels
                        if wheels is fed:
                            continue                # shared wheel inputs: fed once
                        fed = wheels
                    try:
                        method(msg)
                    except InputError:              # counted by the estimator already
                        self.errors += len(self._receivers(feeder, of_wheels))
                    except Exception as err:   # noqa: BLE001 - mirrors node_common's guard
                        for other in self._receivers(feeder, of_wheels):
                            other.estimator.reject(f'{kind}_exception')
                        self.failures.append((feeder.estimator.node, kind, repr(err)))
                if self.record_inputs:
                    _record(self.inputs, kind, msg, self.joints)
        elif steps:                                 # [a truth series]
            times, values = steps[0]
            times.append(_seconds(t_ns))
            values.append(float(msg.data))

    def _receivers(self, feeder, of_wheels: bool) -> list:
        """The feeders a message given to ``feeder`` counts for: itself, and for a
        wheel input each other feeder whose estimator shares its wheel inputs."""
        wheels = feeder.estimator.wheels
        return [f for f in self.feeders
                if f is feeder or (of_wheels and f.estimator.wheels is wheels)]

    def _plan(self, topic: str):
        """What a topic's messages go to: a tuple ((kind, [(feeder, bound method)]
        or None for the IMU, whether it is a wheel input), ...), a list [its truth
        series], or [] (ignored)."""
        name = _normalise(topic)
        kinds = self.routes.get(name)
        if kinds is None:
            series = self.truth.get(name)
            return [series] if series is not None else []
        return tuple((kind, None if kind == 'imu' else
                      [(f, getattr(f, kind)) for f in self.feeders], kind in _WHEEL_KINDS)
                     for kind in kinds)

    def _imu(self, msg) -> None:
        # both nodes take the IMU message; mass_node's answer to it reaches cg_node
        # after cg_node has taken the same message (module docstring)
        self.imu_count += 1
        est = _guarded(self.mass_feeder, 'imu', msg, self.failures)
        if est is not None and self.keep_traces:
            self.mass_trace.add(est, float(msg.linear_acceleration.x))
        cg_out = _guarded(self.cg_feeder, 'imu', msg, self.failures)
        if est is not None:
            self.cg_estimator.add_mass(est.t, est.value)
            self.cg_estimator.add_mass_stddev(est.t, est.stddev)
        height = height_sd = math.nan
        if cg_out is not None:
            height = self.cg_estimator.height
            height_sd = self.cg_estimator.height_stddev
            if self.keep_traces:
                self.cg_trace.add(cg_out, float(msg.linear_acceleration.x), height, height_sd)
        if self.on_imu is not None:
            self.on_imu(msg, est, cg_out, height, height_sd)

    def finish(self) -> ReplayResult:
        """The traces as arrays, the truth, the counters."""
        res = ReplayResult(self.mass_estimator.algorithm, self.mass_trace.finish(),
                           self.cg_trace.finish(), self.mass_estimator, self.cg_estimator)
        res.t0 = None if self.first_ns is None else _seconds(self.first_ns)
        res.t_end = None if self.last_ns is None else _seconds(self.last_ns)
        res.messages, res.imu_samples = self.count, self.imu_count
        res.input_errors, res.exceptions = self.errors, self.failures
        res.truth = {k: (np.array(t, dtype=float), np.array(v, dtype=float))
                     for k, (t, v) in self.truth.items()}
        if self.record_inputs:
            res.inputs = {k: np.array(v, dtype=float).reshape(-1, 2 if k == 'velocity' else 5)
                          for k, v in self.inputs.items()}
        return res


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
    r = Replay(mass_params, cg_params, algorithm, routes, record_inputs)
    feed = r.feed
    for topic, t_ns, msg in messages:
        feed(topic, t_ns, msg)
    return r.finish()


def _guarded(feeder, kind: str, msg, failures: list):
    """``feeder.<kind>(msg)``, with the nodes' guard around it.

    A node's callback never lets an exception out: it counts
    ``<input>_exception`` in the estimator, logs it and publishes nothing for
    that message. The replay does the same (so it stays comparable with the
    nodes) and keeps the error in ``failures``; ``InputError`` passes through.
    """
    try:
        return getattr(feeder, kind)(msg)
    except InputError:
        raise
    except Exception as err:   # noqa: BLE001 - mirrors node_common's guard
        feeder.estimator.reject(f'{kind}_exception')
        failures.append((feeder.estimator.node, kind, repr(err)))
        return None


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
