#!/usr/bin/env python3
"""The README's main job: both nodes, live, on a fixture bag, against the ground truth.

    .venv/bin/python scripts/demo.py                      # bags/acceleration, real time
    .venv/bin/python scripts/demo.py --bag deceleration   # the other paper test
    .venv/bin/python scripts/demo.py --bag acceleration --bag deceleration --rate 2

For each bag: starts the installed ``mass_node`` and ``cg_node`` executables
as processes with the bag's ``params.yaml`` and the evaluation protocol's
start values (``-p initial_mass:=800.0``, ``-p initial_front_axle_distance:=
wheelbase/2``), plays the bag in real time with ``play_bag`` (told which
subscriptions to wait for, so that discovery loses nothing), listens to
``mass``, ``cg/front_axle_distance``, ``cg/height`` and ``/ground_truth/*``, prints a table
every 0.5 s, then the final errors and the whole-run RMSE (every estimate
against the truth in force when it arrived). Every process it started is
stopped by its PID (SIGINT, a bounded wait, then kill). The ROS graph is
private: a random ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""
from __future__ import annotations

import argparse
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from reckf_ros.offline import metrics  # noqa: E402  (the repository, as evaluate uses it)

STOP_TIMEOUT = 10.0         # s: SIGINT, then kill


def private_graph() -> None:
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(0, 232))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)


def executable(name: str) -> list[str]:
    """The installed console script (beside this python first), else the module."""
    beside = Path(sys.executable).parent / name
    if beside.exists():
        return [str(beside)]
    found = shutil.which(name)
    if found:
        return [found]
    package = 'nodes' if name.endswith('_node') else 'offline'
    return [sys.executable, '-m', f'reckf_ros.{package}.{name}']


class Processes:
    """Children started by PID, each stopped by its PID."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = open(self.log_dir / f'{name}.log', 'w')
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ, PYTHONUNBUFFERED='1'))
        log.close()
        self.procs.append((name, proc))
        return proc

    @staticmethod
    def stop(proc: subprocess.Popen) -> int:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=STOP_TIMEOUT)
        return proc.returncode

    def stop_all(self) -> dict[str, int]:
        codes = {name: self.stop(proc) for name, proc in reversed(self.procs)}
        self.procs.clear()
        return codes

    def log(self, name: str) -> str:
        path = self.log_dir / f'{name}.log'
        return path.read_text(errors='replace') if path.exists() else ''


class Listener:
    """The demo's own node: estimates, truth and IMU stamps as they arrive."""

    def __init__(self, node):
        from rclpy.qos import QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Float64
        self.node = node
        self.mass = self.true_mass = self.a = self.true_a = self.h = self.true_h = math.nan
        self.t0 = self.t = None
        # (IMU time of the latest sample seen, estimate, truth in force) per estimate
        self.mass_rows: list[tuple[float, float, float]] = []
        self.a_rows: list[tuple[float, float, float]] = []
        qos = QoSProfile(depth=100)
        node.create_subscription(Float64, 'mass', self.mass_callback, qos)
        node.create_subscription(Float64, 'cg/front_axle_distance', self.a_callback, qos)
        node.create_subscription(Float64, '/ground_truth/mass', self.true_mass_callback, qos)
        node.create_subscription(Float64, '/ground_truth/front_axle_distance',
                                 self.true_a_callback, qos)
        node.create_subscription(Float64, 'cg/height', self.h_callback, qos)
        node.create_subscription(Float64, '/ground_truth/cg_height', self.true_h_callback, qos)
        node.create_subscription(Imu, 'imu', self.imu_callback, qos_profile_sensor_data)

    def imu_callback(self, msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.t0 = t if self.t0 is None else self.t0
        self.t = t - self.t0

    def mass_callback(self, msg):
        self.mass = msg.data
        if math.isfinite(self.true_mass) and self.t is not None:
            self.mass_rows.append((self.t, msg.data, self.true_mass))

    def a_callback(self, msg):
        self.a = msg.data
        if math.isfinite(self.true_a) and self.t is not None:
            self.a_rows.append((self.t, msg.data, self.true_a))

    def h_callback(self, msg):
        self.h = msg.data

    def true_h_callback(self, msg):
        self.true_h = msg.data

    def true_mass_callback(self, msg):
        self.true_mass = msg.data

    def true_a_callback(self, msg):
        self.true_a = msg.data

    @staticmethod
    def scores(rows, **band) -> tuple:
        """RMSE, final error and settle time (reckf_ros.offline.metrics, as evaluate)."""
        if not rows:
            return math.nan, math.nan, None
        t, est, true = (list(c) for c in zip(*rows))
        return (metrics.rmse(est, true), metrics.final_error(est, true),
                metrics.settle_time(t, est, true, 0.0, **band))

    def row(self) -> str:
        t = f'{self.t:7.2f}' if self.t is not None else '      -'
        return (f'{t}  {self.mass:9.1f}  {self.true_mass:9.1f}  '
                f'{self.a:7.3f}  {self.true_a:7.3f}  {self.h:7.3f}  {self.true_h:7.3f}')


HEADER = '  t (s)  mass (kg)  true (kg)    a (m)  true (m)    h (m)  true (m)'


def _seconds(value) -> str:
    return 'never' if value is None else f'{value:.2f} s'


def resolve_bag(name: str) -> Path:
    path = Path(name)
    if not (path / 'metadata.yaml').exists():
        path = REPO / 'bags' / name
    if not (path / 'metadata.yaml').exists():
        raise SystemExit(f'demo: no bag {name!r} (looked for {path}/metadata.yaml)')
    return path


def bag_topics(bag: Path) -> set:
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        return {c.topic if c.topic.startswith('/') else '/' + c.topic
                for c in reader.connections}


def wheelbase(params_file: Path) -> float:
    from reckf_ros import parameters
    values = parameters.load_params_file(params_file, parameters.CG)
    return float(values.get('wheelbase', parameters.defaults(parameters.CG)['wheelbase']))


def run_bag(bag: Path, rate: float, procs: Processes, executor, listener, timeout: float) -> dict:
    params = bag / 'params.yaml'
    a0 = wheelbase(params) / 2.0
    procs.start('mass_node', executable('mass_node') + [
        '--ros-args', '--params-file', str(params), '-p', 'initial_mass:=800.0'])
    procs.start('cg_node', executable('cg_node') + [
        '--ros-args', '--params-file', str(params), '-p', f'initial_front_axle_distance:={a0!r}'])
    node = listener.node

    def spin_until(predicate, limit):
        deadline = time.monotonic() + limit
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return predicate()

    if not spin_until(lambda: node.count_publishers('mass') >= 1
                      and node.count_publishers('cg/front_axle_distance') >= 1
                      and node.count_subscribers('imu') >= 3, 30.0):
        raise RuntimeError('the nodes did not come up within 30 s:\n'
                           + procs.log('mass_node') + procs.log('cg_node'))
    print(f'\n== {bag.name}: playing at rate {rate} ==')
    print(HEADER)
    # who listens is known here: let play_bag wait until all of them matched
    # (discovery of a new process can take a few seconds)
    listeners = {'/imu': 3, '/wheel_torque': 2, '/wheel_speed': 2, '/velocity': 2,
                 '/ground_truth/mass': 1, '/ground_truth/front_axle_distance': 1,
                 '/ground_truth/cg_height': 1}
    in_bag = bag_topics(bag)
    expect = [f'{t}={n}' for t, n in listeners.items() if t in in_bag]
    player = procs.start('play_bag', executable('play_bag') + [
        str(bag), '--rate', str(rate), '--wait', '15']
        + [arg for e in expect for arg in ('--expect', e)])
    deadline = time.monotonic() + timeout
    next_row = time.monotonic() + 0.5
    last_row = None
    while player.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_row:
            next_row += 0.5
            if listener.t is not None:
                last_row = listener.row()
                print(last_row, flush=True)
    spin_until(lambda: False, 0.5)               # the last estimates in flight
    if listener.row() != last_row:
        print(listener.row())
    if player.poll() is None:
        print(f'demo: play_bag still running after {timeout:.0f} s; stopping it')
    m_rmse, m_final, m_settle = listener.scores(listener.mass_rows,
                                                rel_tol=metrics.MASS_REL_TOLERANCE)
    a_rmse, a_final, a_settle = listener.scores(listener.a_rows,
                                                abs_tol=metrics.A_ABS_TOLERANCE)
    result = {
        'bag': bag.name,
        'mass_final_error_kg': m_final, 'mass_rmse_kg': m_rmse, 'mass_settle_s': m_settle,
        'a_final_error_m': a_final, 'a_rmse_m': a_rmse, 'a_settle_s': a_settle,
        'h_final_error_m': listener.h - listener.true_h,
        'mass_estimates': len(listener.mass_rows),
        'a_estimates': len(listener.a_rows),
    }
    codes = procs.stop_all()
    result['exit_codes'] = codes
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--bag', action='append',
                   help="bag name under bags/ or a path (repeatable; default 'acceleration')")
    p.add_argument('--rate', type=float, default=1.0, help='playback rate (default 1: real time)')
    p.add_argument('--timeout', type=float, default=120.0, help='s per bag at most')
    opts = p.parse_args(argv)
    bags = [resolve_bag(b) for b in (opts.bag or ['acceleration'])]

    private_graph()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    log_dir = Path(tempfile.mkdtemp(prefix='reckf_demo_'))
    procs = Processes(log_dir)
    print(f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} (localhost only); node logs in {log_dir}')
    rclpy.init()
    results = []
    try:
        for bag in bags:
            node = rclpy.create_node('reckf_demo')
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            try:
                results.append(run_bag(bag, opts.rate, procs, executor, Listener(node),
                                       opts.timeout))
            finally:
                executor.shutdown()
                node.destroy_node()
    except KeyboardInterrupt:
        print('\ndemo: interrupted')
    finally:
        codes = procs.stop_all()
        rclpy.try_shutdown()
    ok = bool(results) and all(r['mass_estimates'] > 0 and r['a_estimates'] > 0
                               for r in results)
    print('\n== results (estimate - truth; RMSE over every published estimate) ==')
    for r in results:
        print(f"{r['bag']:>14}: mass final {r['mass_final_error_kg']:+8.1f} kg, "
              f"RMSE {r['mass_rmse_kg']:7.1f} kg, settled {_seconds(r['mass_settle_s'])} "
              f"({r['mass_estimates']} estimates) | "
              f"a final {r['a_final_error_m']:+7.3f} m, RMSE {r['a_rmse_m']:6.3f} m, "
              f"settled {_seconds(r['a_settle_s'])} ({r['a_estimates']} estimates) | "
              f"h final {r['h_final_error_m']:+7.3f} m | "
              f"exit codes {r['exit_codes']}")
        ok = ok and all(c == 0 for c in r['exit_codes'].values())
    if codes:
        print(f'stopped early: {codes}')
    if not ok:
        print(f'demo: something went wrong, see the logs in {log_dir}')
        return 1
    shutil.rmtree(log_dir, ignore_errors=True)      # kept only when something failed
    return 0


if __name__ == '__main__':
    sys.exit(main())
