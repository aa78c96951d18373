"""Spinning a node: the executor the ``executor`` parameter names, and a spin
that treats a shutdown in the middle of an executor step as a shutdown.

The EventsExecutor is spun in slices of :data:`EVENTS_SPIN_TIMEOUT` inside
C++ (``spin_until_future_complete`` on a future that never completes), not
one ``spin_once`` per event from Python: a timer event costs 28 µs of CPU
instead of 59 µs on this machine (docs/benchmarks.md).
"""
from __future__ import annotations

import rclpy
from rclpy._rclpy_pybind11 import RCLError
import rclpy.executors
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
import rclpy.task

EVENTS_SPIN_TIMEOUT = 0.1         # s: one EventsExecutor spin slice (see spin)

#: a Ctrl-C while an EventsExecutor slice runs is held until the slice returns
#: (see :func:`sigint_deferred`)
_DEFERRED = {'on': False, 'pending': False}


def sigint_deferred() -> bool:
    """True while an EventsExecutor slice runs (the interrupt is then noted and
    raised when the slice has returned, in Python).

    The SIGINT handler's KeyboardInterrupt otherwise fires in whatever Python
    the slice runs from C++ (a callback, the executor's own update of the node's
    entities). An update cut short that way can, by rclpy's source (the tracked
    entity set is replaced only after every new entity's callback is
    registered), leave a callback registered that the executor's shutdown does
    not know, and its destruction aborts the process ("Destroying callback
    manager with callbacks remaining", exit -6: seen in 3 full test runs under
    load of about 150 node starts each; not reproduced in 150 starts and stops
    alone, so the mechanism is inferred, not shown). rclpy's own handler has
    shut the context down already, which ends the slice."""
    if _DEFERRED['on']:
        _DEFERRED['pending'] = True
        return True
    return False


def sigint_pending() -> bool:
    """A Ctrl-C is held (:func:`sigint_deferred`): the context is shutting down, so
    the slice's remaining inputs are dropped and a publish that fails on it is the
    shutdown, not an error."""
    return _DEFERRED['pending']


def make_executor(kind: str, context=None):
    """``'events'``: rclpy's EventsExecutor (rclpy >= 7.1.4), else (or when it is
    missing) the SingleThreadedExecutor."""
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(node, executor=None) -> None:
    """``rclpy.spin(node)`` until shutdown; a shutdown in the middle of an executor
    step is a shutdown too, not a crash.

    rclpy's SIGINT handler shuts the context down from its own thread: an
    executor step already past its ``ok()`` check then fails making its wait
    set (``RCLError: ... the given context is not valid``), and Ctrl-C printed
    a traceback and exited 1 (seen in CI on a loaded machine). Raised again
    while the context is still valid.
    """
    try:
        if executor is None or isinstance(executor, rclpy.executors.Executor):
            rclpy.spin(node, executor)
        else:
            # the EventsExecutor (a C++ class): its spin() and its spin_once()
            # without a timeout run no callback at all (rclpy 7.1.6, seen here);
            # spin_until_future_complete with a timeout runs every event of the
            # slice in C++ (half the cost per event of one spin_once each), and
            # the loop sees the shutdown
            executor.add_node(node)
            never = rclpy.task.Future()
            ok = node.context.ok
            try:
                while ok():
                    _DEFERRED['on'] = True
                    try:
                        executor.spin_until_future_complete(never, EVENTS_SPIN_TIMEOUT)
                    finally:
                        _DEFERRED['on'] = False
                    if _DEFERRED['pending']:
                        raise KeyboardInterrupt
            finally:
                executor.remove_node(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RCLError, RuntimeError):
        # RuntimeError: Ctrl-C under load, with either executor: a message taken
        # as the context shuts down fails its conversion ("Unable to convert
        # call argument '0' to Python object"); a shutdown, not a crash
        if node.context.ok():
            raise
