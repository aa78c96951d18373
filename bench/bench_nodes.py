"""mass_node latency (imu published -> mass received) and drops at 100 Hz and 1 kHz.

    .venv/bin/python bench/bench_nodes.py [--rates 100 1000] [--seconds 10 5] [--json FILE]

Starts the installed ``mass_node`` executable as a subprocess on a private
random ``ROS_DOMAIN_ID`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, and
from a bench node publishes, per period, ``wheel_torque``, ``wheel_speed``,
``velocity`` and then ``imu`` (a drive on the filters' models that updates at
every sample), paced by the wall clock. Each ``mass`` message is matched to
the IMU sample it answers by value: the bench runs the same
MassEstimator/MessageFeeder on the same messages, so it knows the k-th
estimate exactly (estimates are distinct floats). Latency = receive time -
publish time of that IMU message (same process clock). 'dropped' = IMU
messages published without a mass answer within 2 s after the last one;
'unmatched' = answers whose value the offline run never produced (an input
lost on the way, or the node taking the four subscriptions' messages in
another order than published, makes its estimate differ from the offline
one). When values do not match but every IMU got its answer, the answers are
matched by order (the node answers each IMU message once, in order): exact
again. With answers missing, order matching gives an upper bound.

The subprocess is stopped by its PID (SIGINT, then SIGKILL after 10 s).
Reports figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))
sys.path.insert(0, str(TOP / 'bench'))

os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(0, 232))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)

import numpy as np  # noqa: E402

T_START = 1_700_000_000.0          # stamp time of the first sample, s


def node_executable() -> str:
    exe = Path(sys.executable).parent / 'mass_node'
    return str(exe) if exe.exists() else (shutil.which('mass_node') or 'mass_node')


def build_inputs(rate: float, seconds: float):
    """rclpy messages per period: (torque, speed, velocity, imu) on the bench drive."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from bench_evaluate import truth_at, P
    from reckf_ros.parameters import DEFAULT_WHEEL_JOINTS
    n = int(round(rate * seconds))
    dt = 1.0 / rate
    rng = np.random.default_rng(3)
    t_rel = np.arange(n) * dt + 5.0            # 5 s in: force well away from zero
    v, acc, f_front, f_rear, w_f, w_r = truth_at(t_rel)
    torque = np.column_stack([f_front / 2, f_front / 2, f_rear / 2, f_rear / 2]) * P['R'] \
        + (P['J'] * acc / P['R'])[:, None]
    out = []
    for k in range(n):
        ns = int(round((T_START + k * dt) * 1e9))
        hdr = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='base_link')
        tq = JointState(header=hdr, name=list(DEFAULT_WHEEL_JOINTS),
                        effort=[float(x) for x in torque[k] + rng.normal(size=4)])
        ws = JointState(header=hdr, name=list(DEFAULT_WHEEL_JOINTS),
                        velocity=[float(x) for x in np.array([w_f[k], w_f[k], w_r[k], w_r[k]])
                                  + rng.normal(size=4) * 0.005])
        vel = TwistStamped(header=hdr)
        vel.twist.linear.x = float(v[k] + rng.normal() * 0.02)
        imu = Imu(header=hdr)
        imu.linear_acceleration.x = float(acc[k] + rng.normal() * 0.15)
        imu.linear_acceleration.z = 9.81
        out.append((tq, ws, vel, imu))
    return out


def expected_estimates(inputs) -> dict:
    """value -> IMU indices (ascending), from the same estimator code the node runs.

    A value repeats while the gating skips updates; answers are matched to
    the first index not yet used.
    """
    from reckf_ros.nodes.conversions import MessageFeeder
    from reckf_ros.estimators import MassEstimator
    feeder = MessageFeeder(MassEstimator({'initial_mass': 800.0}))
    out: dict = {}
    for k, (tq, ws, vel, imu) in enumerate(inputs):
        feeder.wheel_torque(tq)
        feeder.wheel_speed(ws)
        feeder.velocity(vel)
        out.setdefault(feeder.imu(imu).value, []).append(k)
    return out


def measure(rate: float, seconds: float, warmup: int) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    inputs = build_inputs(rate, seconds)
    expected = expected_estimates(inputs)
    proc = subprocess.Popen([node_executable(), '--ros-args', '-p', 'initial_mass:=800.0',
                             '--log-level', 'warn'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node('bench_nodes_driver', context=ctx)
    qos = QoSProfile(depth=100)
    pubs = [node.create_publisher(JointState, 'wheel_torque', qos),
            node.create_publisher(JointState, 'wheel_speed', qos),
            node.create_publisher(TwistStamped, 'velocity', qos),
            node.create_publisher(Imu, 'imu', qos)]
    received = []                                   # (perf_counter_ns, value)
    sub = node.create_subscription(
        Float64, 'mass', lambda m: received.append((time.perf_counter_ns(), m.data)),
        QoSProfile(depth=10000))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.01)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    result = {'rate_hz': rate, 'seconds': seconds, 'imu_published': len(inputs)}
    try:
        deadline = time.monotonic() + 30.0
        while not (all(p.get_subscription_count() >= 1 for p in pubs)
                   and sub.get_publisher_count() >= 1):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError('mass_node not discovered within 30 s: '
                                   + (proc.stderr.read().decode() if proc.poll() is not None
                                      else ''))
            time.sleep(0.05)
        time.sleep(0.5)                # let the endpoints match both ways
        sent = np.zeros(len(inputs), dtype=np.int64)
        period_ns = int(round(1e9 / rate))
        t0 = time.perf_counter_ns()
        late = 0
        for k, msgs in enumerate(inputs):
            due = t0 + k * period_ns
            while True:
                now = time.perf_counter_ns()
                if now >= due:
                    break
                if due - now > 2_000_000:
                    time.sleep((due - now - 1_000_000) / 1e9)
            if now - due > period_ns:
                late += 1
            for p, m in zip(pubs[:3], msgs[:3]):
                p.publish(m)
            sent[k] = time.perf_counter_ns()
            pubs[3].publish(msgs[3])
        pub_s = (time.perf_counter_ns() - t0) / 1e9
        # wait (bounded) until the answers stop coming
        last_n, quiet_since = -1, time.monotonic()
        while time.monotonic() - quiet_since < 2.0:
            if len(received) != last_n:
                last_n, quiet_since = len(received), time.monotonic()
            if len(received) >= len(inputs):
                break
            time.sleep(0.05)
    finally:
        stop.set()
        spinner.join(timeout=2.0)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    lat, unmatched, order_lat, series, last_k = [], 0, [], [], -1
    for j, (t_recv, value) in enumerate(received):
        if j >= warmup:
            # the j-th answer belongs to IMU k >= j (answers come in order, some
            # may be missing), so recv - sent[j] bounds the latency from above
            order_lat.append((t_recv - sent[j]) / 1e3)
        ks = expected.get(value)
        k = next((i for i in ks if i > last_k), None) if ks else None
        if k is None:
            unmatched += 1
            continue
        last_k = k
        if k >= warmup:
            lat.append((t_recv - sent[k]) / 1e3)
            series.append((k, (t_recv - sent[k]) / 1e3))
    if unmatched == 0:
        kind = 'exact (matched by value)'
    elif len(received) == len(inputs):
        # one answer per IMU, in IMU order, none lost: the order is the match
        lat, kind = order_lat, 'exact (matched by order; values differ from offline)'
    else:
        lat, kind = order_lat, 'upper bound (order-matched, answers missing)'
    lat_sorted = sorted(lat)
    result['latency_kind'] = kind
    result['slowest'] = sorted(series, key=lambda kv: -kv[1])[:10]
    result['publish_rate_hz'] = len(inputs) / pub_s
    result['answer_rate_hz'] = ((len(received) - 1) / ((received[-1][0] - received[0][0]) / 1e9)
                                if len(received) > 1 else None)
    result['last_answer_after_last_publish_ms'] = (
        (received[-1][0] - sent[-1]) / 1e6 if received else None)

    def pct(p):
        return lat_sorted[min(len(lat_sorted) - 1, int(p / 100 * len(lat_sorted)))] \
            if lat_sorted else None
    result.update(
        publish_wall_s=pub_s, publisher_late_periods=late, mass_received=len(received),
        dropped=len(inputs) - len(received), unmatched=unmatched,
        latency_us_median=statistics.median(lat) if lat else None,
        latency_us_p99=pct(99), latency_us_max=lat_sorted[-1] if lat_sorted else None,
        latency_samples=len(lat))
    return result


def main(argv=None) -> int:
    from bench_core import machine
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0])
    ap.add_argument('--seconds', type=float, nargs='+', default=[10.0, 5.0])
    ap.add_argument('--warmup', type=int, default=20, help='first IMU samples left out')
    ap.add_argument('--json', metavar='FILE')
    args = ap.parse_args(argv)
    secs = args.seconds + [args.seconds[-1]] * (len(args.rates) - len(args.seconds))
    res = {'machine': machine(), 'domain_id': os.environ['ROS_DOMAIN_ID'],
           'rmw': os.environ.get('RMW_IMPLEMENTATION', 'default'), 'runs': []}
    print(f'mass_node latency, imu published -> mass received; domain '
          f'{res["domain_id"]}; {res["machine"]["cpu"]}, nproc {res["machine"]["nproc"]}')
    print(f'{"rate":>7} {"IMU sent":>9} {"received":>9} {"dropped":>8} {"unmatched":>9} '
          f'{"median us":>10} {"p99 us":>9} {"max us":>9} {"pub Hz":>7} {"answer Hz":>9}  latency')
    for rate, s in zip(args.rates, secs):
        r = measure(rate, s, args.warmup)
        res['runs'].append(r)

        def f(x):
            return f'{x:.0f}' if x is not None else 'n/a'
        print(f'{rate:>5.0f}Hz {r["imu_published"]:>9} {r["mass_received"]:>9} '
              f'{r["dropped"]:>8} {r["unmatched"]:>9} {f(r["latency_us_median"]):>10} '
              f'{f(r["latency_us_p99"]):>9} {f(r["latency_us_max"]):>9} '
              f'{r["publish_rate_hz"]:>7.0f} {f(r["answer_rate_hz"]):>9}  {r["latency_kind"]}')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
