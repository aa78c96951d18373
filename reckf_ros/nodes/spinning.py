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
                    executor.spin_until_future_complete(never, EVENTS_SPIN_TIMEOUT)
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
