"""Plumbing both estimator nodes share: parameters, QoS, diagnostics, reset, guards.

A node here is a thin shell around one estimator object
(:class:`~reckf_ros.estimators.MassEstimator` or
:class:`~reckf_ros.estimators.CGEstimator`) and its
:class:`~reckf_ros.nodes.conversions.MessageFeeder`: callbacks hand messages to the
feeder and publish what the estimator returns; they do no math.

Parameters come from the one table, :mod:`reckf_ros.parameters`:

* the on-set callback (registered before declaring, so start values are
  checked too) validates every change with :func:`parameters.coerce` and
  :func:`parameters.validate_together` against the would-be full set, and
  refuses nonsense with a reason;
* the post-set callback pushes accepted values into
  ``estimator.set_params`` (the estimate is kept);
* a pre-set callback turns an integer given for a double parameter
  (``ros2 param set /mass_node initial_mass 900``) into a double, and the
  same is done for overrides at start (``-p initial_mass:=800``).

Per message: each input is taken serialized (``raw=True``) and decoded once
with the straight CDR decoders of :mod:`reckf_ros.offline.cdr` (the ones
``estimate`` uses; rclpy's own conversion built seven Python message objects
per IMU message, about a quarter of the node's CPU), and each output goes out as
pre-encoded CDR bytes (:func:`raw_publisher`). The reorder window's flush
timer stops while no input arrives. No parameter is looked up per
message.

Time: every estimate is stamped by the messages' ``header.stamp`` (inside
the feeder). The node clock (wall or ``/clock`` with ``use_sim_time``) only
drives the 1 Hz diagnostics timer. The ``now`` of the input-age check is in
stamp time: the stamp of the newest input plus the wall time elapsed since it
arrived, so it works with bag stamps and sim time alike.
"""
from __future__ import annotations

import math
import signal
import sys
import time
import traceback
from collections import Counter
from typing import Any, Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from std_srvs.srv import Trigger

from .. import parameters
from ..offline import cdr
from . import cli, reorder
from .conversions import InputError, MessageFeeder
from .spinning import make_executor, sigint_deferred, sigint_pending, spin

#: inputs: best effort matches reliable and best-effort publishers alike
#: (depth: 1 s of a 1 kHz input, so a pause of the node - a reset, a GC - loses nothing)
INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
#: outputs: reliable, so reliable and best-effort subscribers both receive them
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

DIAGNOSTICS_PERIOD = 1.0          # s (node clock)
WARN_THROTTLE = 5.0               # s (wall) between two warnings of one kind
REORDER_FLUSH_PERIOD = 0.02       # s (wall): how often held inputs are checked for a quiet input

_LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
           'ERROR': DiagnosticStatus.ERROR, 'STALE': DiagnosticStatus.STALE}


class StartupError(RuntimeError):
    """A parameter value at start makes no sense; the node must not run."""


def parameter_descriptor(spec: parameters.ParamSpec) -> ParameterDescriptor:
    """A ``ParameterDescriptor`` from one row of the parameter table.

    Bounded numbers get a range (rclpy enforces it and refuses out-of-range
    values itself); an open lower bound (strictly above) and the validation
    rclpy cannot express are left to the on-set callback. A range with an
    infinite end is not given to rclpy at all (``.inf`` is a valid value).
    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    default = spec.default
    d = ParameterDescriptor(description=f'{spec.description}{unit}; default {default}')
    constraints = []
    if spec.low is not None:
        constraints.append(f'{">" if spec.low_open else ">="} {spec.low}')
    if spec.high is not None:
        constraints.append(f'<= {spec.high}')
    if spec.name == 'algorithm':
        constraints.append('one of ' + ', '.join(parameters.ALGORITHMS))
    if spec.name == 'pitch_source':
        constraints.append('one of ' + ', '.join(parameters.PITCH_SOURCES))
    if spec.name == 'wheel_joints':
        constraints.append('4 different non-empty names: FL, FR, RL, RR')
    if spec.name == 'steering_joints':
        constraints.append('empty, or 2 different non-empty names: FL, FR')
    if spec.kind is list and not default:
        d.dynamic_typing = True       # rclpy types an empty default as a byte array
    if constraints:
        d.additional_constraints = ' and '.join(constraints)
    finite = (spec.low is not None and spec.high is not None
              and math.isfinite(spec.low) and math.isfinite(spec.high))
    if finite and spec.kind is float:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif finite and spec.kind is int:
        d.integer_range = [IntegerRange(
            from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


def _as_double(param: Parameter) -> Parameter:
    """An INTEGER value for a double parameter, as DOUBLE (800 -> 800.0)."""
    spec = parameters.PARAMS.get(param.name)
    if (spec is not None and spec.kind is float
            and param.type_ == Parameter.Type.INTEGER):
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    return param


def cdr_decoder(msg_type) -> Callable:
    """The straight CDR decoder (:mod:`reckf_ros.offline.cdr`) of an rclpy message class."""
    package = msg_type.__module__.split('.')[0]
    return cdr.decoder(f'{package}/msg/{msg_type.__name__}')


def raw_publisher(publisher) -> Callable[[bytes], None]:
    """``publish(cdr_bytes)`` for an rclpy publisher, without its per-call type
    dispatch (``Publisher.publish`` checks the message class, then bytes)."""
    return publisher.handle.publish_raw


class EstimatorNode(Node):
    """Base of ``mass_node`` and ``cg_node``: one estimator behind ROS plumbing.

    Subclasses create their topics and implement ``*_callback`` methods that
    only call ``self.feeder`` and publish; :meth:`subscribe` wraps each one so
    that a refused input is counted and warned about (throttled) and an
    unexpected exception is logged and counted, never raised into the
    executor.
    """

    def __init__(self, node_name: str, estimator_class, **kwargs):
        super().__init__(node_name, **kwargs)
        self.table = estimator_class.node          # key into the parameter table
        self.param_names = parameters.names_for(self.table)
        self.estimator = None
        self.feeder: Optional[MessageFeeder] = None
        self.received: Counter = Counter()          # messages arrived, by input
        self.callback_errors = 0
        self._last_stamp: Optional[float] = None     # stamp of the latest input (s)
        self._last_arrival = 0.0                     # its wall arrival (monotonic)
        self._last_warned: dict[str, float] = {}
        self._refused: set[str] = set()
        self._input_index: dict[str, int] = {n: i for i, n in enumerate(reorder.TIE_ORDER)}
        self._handlers: dict[int, tuple] = {}
        self._reorder: Optional[reorder.ReorderBuffer] = None
        self._reorder_timer = None
        self._flush_armed = False                    # the flush timer is running

        try:
            values = self._declare_parameters()
            try:
                self.estimator = estimator_class(values)
            except (KeyError, ValueError) as err:
                raise StartupError(f'{node_name}: bad parameters: {err}') from None
        except StartupError:
            self.destroy_node()           # nothing half-built stays in the graph
            raise
        self.feeder = MessageFeeder(self.estimator)
        self.executor_name = values['executor']
        self._configure_reorder(values['reorder_window'], values['reorder_max_messages'])

        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', OUTPUT_QOS)
        self.diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD,
                                                   self.diagnostics_callback)
        self.reset_srv = self.create_service(Trigger, '~/reset', self.reset_callback)

    # ------------------------------------------------------------ parameters
    def _declare_parameters(self) -> dict[str, Any]:
        # callbacks first, so the start values pass the same checks
        self.add_pre_set_parameters_callback(self.coerce_parameters_callback)
        self.add_on_set_parameters_callback(self.validate_parameters_callback)
        self.add_post_set_parameters_callback(self.apply_parameters_callback)
        overrides = getattr(self, '_parameter_overrides', None)
        if isinstance(overrides, dict):       # '-p initial_mass:=800' -> 800.0
            for name in self.param_names:
                if name in overrides:
                    overrides[name] = _as_double(overrides[name])
        specs = [parameters.PARAMS[n] for n in self.param_names]
        try:
            self.declare_parameters('', [(s.name, parameters.defaults(self.table)[s.name],
                                          parameter_descriptor(s)) for s in specs])
        except (ParameterException, TypeError, ValueError) as err:
            raise StartupError(f'{self.get_name()}: bad parameter at start: {err}') from None
        return self.parameter_values()

    def parameter_values(self) -> dict[str, Any]:
        """Current values of this node's table parameters."""
        return {n: self.get_parameter(n).value for n in self.param_names
                if self.has_parameter(n)}

    def coerce_parameters_callback(self, params: list[Parameter]) -> list[Parameter]:
        """Pre-set: an integer for a double parameter becomes a double."""
        return [_as_double(p) for p in params]

    def validate_parameters_callback(self, params: list[Parameter]) -> SetParametersResult:
        """On-set: refuse (with the reason) what the table or the combination refuses."""
        candidate = self.parameter_values()
        for p in params:
            if p.name not in self.param_names:
                continue                    # e.g. use_sim_time: not ours to judge
            try:
                candidate[p.name] = parameters.coerce(p.name, p.value)
            except (KeyError, ValueError) as err:
                return SetParametersResult(successful=False, reason=str(err))
            if (p.name == 'executor' and self.estimator is not None
                    and candidate[p.name] != self.executor_name):
                return SetParametersResult(successful=False, reason=(
                    'executor is read at start only; restart the node with -p executor:=...'))
        reason = parameters.validate_together(candidate)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def apply_parameters_callback(self, params: list[Parameter]) -> None:
        """Post-set: accepted values go into the estimator at once (estimate kept)."""
        if self.estimator is None:          # still declaring
            return
        changes = {p.name: p.value for p in params if p.name in self.param_names}
        if not changes:
            return
        ours = {k: changes[k] for k in parameters.NODE_ONLY if k in changes}
        theirs = {k: v for k, v in changes.items() if k not in ours}
        try:
            if theirs:
                self.estimator.set_params(theirs)
        except (KeyError, ValueError) as err:     # validated before; should not happen
            self.get_logger().error(f'estimator refused accepted parameters {changes}: {err}')
            return
        if 'reorder_window' in ours or 'reorder_max_messages' in ours or 'max_time_jump' in theirs:
            values = self.parameter_values()
            values.update(ours)
            self._configure_reorder(values['reorder_window'], values['reorder_max_messages'])
        self.get_logger().info(f'parameters changed: {changes}')

    # ----------------------------------------------------------------- inputs
    def subscribe(self, msg_type, topic: str, callback: Callable) -> Any:
        """A best-effort subscription; its messages go through the reorder window
        (stamped inputs) to ``callback(msg, t)``, guarded (see class doc)."""
        stamped = topic in reorder.TIE_ORDER
        index = self._input_index.setdefault(topic, len(self._input_index))
        self._handlers[index] = (topic, callback)
        return self.create_subscription(
            msg_type, topic, self._arrival(topic, index, stamped, cdr_decoder(msg_type)),
            INPUT_QOS, raw=True)

    # the wheel and speed inputs of both nodes: straight to the feeder
    def wheel_torque_callback(self, msg, t=None):
        self.feeder.wheel_torque(msg, t)

    def wheel_speed_callback(self, msg, t=None):
        self.feeder.wheel_speed(msg, t)

    def velocity_callback(self, msg, t=None):
        self.feeder.velocity(msg, t)

    def _arrival(self, name: str, index: int, stamped: bool, decode: Callable) -> Callable:
        received = self.received
        monotonic = time.monotonic

        def arrival_callback(raw: bytes):
            if sigint_pending():
                return                          # shutting down (spinning.sigint_deferred)
            received[name] += 1
            try:
                msg = decode(raw)
            except cdr.CdrError as err:
                self._undecodable(name, err)
                return
            if not stamped:                     # 'mass': no header, applied at once
                self._apply(index, msg, math.nan)
                return
            stamp = msg.header.stamp
            sec, nsec = stamp.sec, stamp.nanosec
            t = sec + nsec * 1e-9                # as conversions.stamp_seconds
            self._last_stamp = t
            self._last_arrival = monotonic()
            buffer = self._reorder
            if buffer is None:
                self._apply(index, msg, t)
                return
            if not buffer.push(index, sec * 1_000_000_000 + nsec, (msg, t)):
                self._late(name)
            if not self._flush_armed:
                self._arm_flush(True)              # inputs flow: watch for a quiet spell
        arrival_callback.__name__ = f'{name}_arrival_callback'
        return arrival_callback

    def _undecodable(self, name: str, err: Exception) -> None:
        """Bytes that are not the topic's type: refused and counted."""
        self.estimator.reject(f'{name}_undecodable')
        self.warn_throttled(f'{name}.undecodable', f"'{name}' input refused: {err}")

    def _apply_held(self, index: int, item) -> None:
        self._apply(index, item[0], item[1])

    def _apply(self, index: int, msg, t: float) -> None:
        """One input to its callback, in order; a refused input is counted and
        warned about (throttled), any other exception logged and counted."""
        name, callback = self._handlers[index]
        try:
            callback(msg, t)
        except InputError as err:
            self._refused.add(name)
            self.warn_throttled(f'{name}.{err.reason}',
                                f"'{name}' input refused ({err.reason}): {err}")
            return
        except Exception:   # noqa: BLE001 - never take the node down; log and count
            if sigint_pending():
                return                          # a publish on the context Ctrl-C shut down
            self.callback_errors += 1
            if self.estimator is not None:
                self.estimator.reject(f'{name}_exception')
            self.warn_throttled(f'{name}.exception',
                                f"unexpected error handling '{name}':\n"
                                + traceback.format_exc(), error=True)
            return
        if self._refused and name in self._refused:
            self._refused.discard(name)
            self.get_logger().info(f"'{name}' input accepted again")

    def _late(self, name: str) -> None:
        """An input stamped before one already applied: refused and counted; a
        late IMU message still gets its answer (the current estimate)."""
        self.estimator.reject(f'{name}_late')
        self.warn_throttled(f'{name}.late', f"'{name}' input refused: stamped before an "
                            f'input already applied, more than reorder_window before the '
                            f'newest')
        if name == 'imu':
            try:
                self.publish_current()
            except Exception:   # noqa: BLE001 - as _apply
                self.callback_errors += 1
                self.warn_throttled('imu.exception', 'publishing failed:\n'
                                    + traceback.format_exc(), error=True)

    def publish_current(self) -> None:
        """Publish the current estimate without an update (a late IMU message)."""
        raise NotImplementedError

    def _configure_reorder(self, window: float, max_messages: int) -> None:
        """Reorder window on (window > 0) or off; what is held goes on first."""
        if window <= 0.0:
            if self._reorder is not None:
                self._reorder.flush()
            self._reorder = None
            self._arm_flush(False)
            return
        restart = float(self.estimator.params['max_time_jump'])
        if self._reorder is None:
            self._reorder = reorder.ReorderBuffer(
                reorder.TIE_ORDER, window, max_messages, self._apply_held, restart)
        else:
            self._reorder.configure(window, max_messages, restart)
        if self._reorder_timer is None:
            # wall time (steady): with use_sim_time the node clock may stand still
            self._reorder_timer = self.create_timer(
                REORDER_FLUSH_PERIOD, self.reorder_flush_callback,
                clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._flush_armed = True

    def _arm_flush(self, on: bool) -> None:
        timer = self._reorder_timer
        if timer is None or on == self._flush_armed:
            return
        if on:
            timer.reset()
        else:
            timer.cancel()
        self._flush_armed = on

    def reorder_flush_callback(self) -> None:
        """Nothing arrived for a window of wall time: what is held goes on, and the
        timer stops until the next input arrives (an idle node has no timer)."""
        buffer = self._reorder
        if buffer is None or time.monotonic() - self._last_arrival > buffer.window_ns * 1e-9:
            if buffer is not None:
                buffer.flush()
            self._arm_flush(False)

    def warn_throttled(self, key: str, message: str, error: bool = False) -> None:
        """Log at most once per ``WARN_THROTTLE`` seconds for each ``key``."""
        now = time.monotonic()
        last = self._last_warned.get(key)
        if last is not None and now - last < WARN_THROTTLE:
            return
        self._last_warned[key] = now
        # two call sites: rclpy refuses one site logging at two severities
        if error:
            self.get_logger().error(message)
        else:
            self.get_logger().warning(message)

    def note_estimate(self, est) -> None:
        """Warn (throttled) about IMU samples that could not be used for a reason
        worth telling: stale inputs, non-finite IMU data, a filter failure."""
        why = getattr(est, 'skipped', None)
        if not why:
            return
        if why.startswith('stale_') or why in ('imu_non_finite', 'filter_failure'):
            self.warn_throttled(f'skipped.{why}', f'no {self.estimator.state_name} update: {why}',
                                error=(why == 'filter_failure'))

    # ------------------------------------------------------------ diagnostics
    def stamp_now(self) -> Optional[float]:
        """'Now' in stamp time: newest input stamp + wall time since it arrived."""
        if self._last_stamp is None:
            return None
        return self._last_stamp + (time.monotonic() - self._last_arrival)

    def diagnostics_status(self) -> DiagnosticStatus:
        level, message, values = self.estimator.diagnostics(self.stamp_now())
        values = dict(values)
        values['callback_errors'] = str(self.callback_errors)
        for name, count in sorted(self.received.items()):
            values[f'received.{name}'] = str(count)
        buffer = self._reorder
        values['reorder_held'] = str(len(buffer) if buffer is not None else 0)
        values['late_inputs'] = str(sum(buffer.late) if buffer is not None else 0)
        values['out_of_order_inputs'] = str(sum(buffer.out_of_order) if buffer is not None
                                            else 0)
        status = DiagnosticStatus()
        status.level = _LEVELS.get(level, DiagnosticStatus.ERROR)
        status.name = f'{self.get_name()}: {self.estimator.state_name} estimator'
        status.message = message
        status.hardware_id = ''
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        return status

    def diagnostics_callback(self) -> None:
        try:
            msg = DiagnosticArray()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.status = [self.diagnostics_status()]
            self.diagnostics_pub.publish(msg)
        except Exception:   # noqa: BLE001 - a diagnostics failure must not stop the node
            self.callback_errors += 1
            self.warn_throttled('diagnostics.exception', 'diagnostics failed:\n'
                                + traceback.format_exc(), error=True)

    # ------------------------------------------------------------------ reset
    def reset_callback(self, request, response):
        """``~/reset`` (std_srvs/Trigger): back to the initial value and variance."""
        self.estimator.reset()
        response.success = True
        response.message = (f'{self.estimator.state_name} estimate reset to '
                            f'{self.estimator.estimate:.6g}')
        self.get_logger().info(response.message)
        return response



def _one_sigint() -> None:
    """Ctrl-C stops the node as before (KeyboardInterrupt, after rclpy's own
    handler, which calls this one, has shut the context down); every SIGINT
    after the first is ignored.

    A Ctrl-C in the terminal of ``ros2 launch`` reaches each node twice: the
    terminal's SIGINT to the process group, then launch's own a few ms later.
    The second broke the clean-up (a KeyboardInterrupt in ``destroy_node``,
    exit -2; seen in a launch run).
    Installed before ``rclpy.init`` so that rclpy's handler chains to it; a
    process started with SIGINT ignored keeps it ignored.
    """
    def first(signum, frame):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if not sigint_deferred():        # inside an EventsExecutor slice: raised after it
            raise KeyboardInterrupt
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, first)


def _shutdown_executor(executor, name: str) -> None:
    """``executor.shutdown``, retried once when it did not finish.

    The EventsExecutor tears its callbacks down only if it gets its spin lock
    within the timeout (rclpy's events_executor.cpp); if not, it returns False
    with them still registered, and its destruction would abort the process. A
    second, longer try; what happened is said on stderr. (The abort seen in test
    runs came with a shutdown that had returned True: spinning.sigint_deferred.)"""
    for timeout in (1.0, 10.0):
        try:
            if executor.shutdown(timeout_sec=timeout) is not False:
                return
            why = f'not done within {timeout:g} s'
        except Exception as err:     # noqa: BLE001 - shutting down: the rest still runs
            why = f'{type(err).__name__}: {err}'
        print(f'{name}: executor shutdown {why}', file=sys.stderr)


def run(node_class, name: str, args=None) -> int:
    """The body of a node's ``main`` (the Jazzy demo_nodes_py talker shape).

    The command line first (:func:`reckf_ros.nodes.cli.check`): ``--help``
    prints the help and returns 0; malformed or unknown ROS arguments (``-p
    name=value`` without ``:=``, a params file that is missing or not YAML) and
    unknown options (``--bogus-flag``) print one line and return 2. A refused
    start parameter is logged and returns 1. The executor is the one
    the ``executor`` parameter names (read here, once).
    """
    code = cli.check(node_class, name, args)
    if code is not None:
        return code
    _one_sigint()
    try:
        rclpy.init(args=args)
    except RCLError as err:
        print(f'{name}: cannot start: {cli.rcl_reason(err)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        rclpy.try_shutdown()
        return 0
    node = executor = None
    try:
        node = node_class()
        executor = make_executor(node.executor_name, node.context)
        spin(node, executor)
    except StartupError as err:
        rclpy.logging.get_logger(name).fatal(str(err))
        return 1
    except KeyboardInterrupt:
        pass                   # Ctrl-C while starting (before the executor spins)
    finally:
        # the executor lets go of the node's entities before they are destroyed
        # (rclpy #1644: destroying entities an EventsExecutor still holds crashes;
        # removing the node first unregisters their callbacks, so none is left
        # queued when the executor goes: "Destroying callback manager with
        # callbacks remaining", an abort, was seen with inputs still arriving)
        if executor is not None:
            if node is not None:
                try:
                    executor.remove_node(node)
                except Exception:    # noqa: BLE001 - shutting down: the rest still runs
                    pass
            _shutdown_executor(executor, name)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


# ------------------------------------------------------------- config files
_CONFIG_HEADER = """Parameters of {node} (reckf_ros): {what}.

Usage: ros2 run reckf_ros {node} --ros-args --params-file config/{node}.yaml
Every key: meaning [unit]; default. Units are SI. Every parameter can be
changed at run time with `ros2 param set /{node} NAME VALUE`; a value that
makes no sense is refused with a reason and the estimate is kept.
Generated from reckf_ros/param_table.py (the one parameter table) by
`python -c "from reckf_ros.nodes.node_common import write_configs; write_configs('config')"`;
a test checks that this file still matches the table."""

_WHAT = {parameters.MASS: 'online vehicle mass estimation',
         parameters.CG: 'online CG position (distance to the front axle)'}


def config_yaml(node: str) -> str:
    """The text of ``config/<node>.yaml``: every parameter at its default, commented."""
    header = _CONFIG_HEADER.format(node=node, what=_WHAT[node])
    return parameters.params_yaml({node: parameters.defaults(node)}, header)


def write_configs(directory) -> None:
    """(Re)write ``config/mass_node.yaml`` and ``config/cg_node.yaml``."""
    from pathlib import Path
    for node in parameters.BOTH:
        (Path(directory) / f'{node}.yaml').write_text(config_yaml(node), encoding='utf-8')
