"""mass_node and cg_node together, live: latency, drops, CPU, memory, equality with offline.

    .venv/bin/python bench/bench_nodes.py [--rates 100 1000] [--seconds 20]
        [--executor events single_threaded] [--soak SECONDS] [--json FILE]

Starts the installed ``mass_node`` and ``cg_node`` executables as subprocesses
on a private random ``ROS_DOMAIN_ID`` with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (``-p executor:=...``), and from a
bench node publishes, paced by the wall clock, ``imu``, ``wheel_torque`` and
``wheel_speed`` at the rate and ``velocity`` at 100 Hz (at most), a drive on
the filters' models that updates at every sample; the messages of one period
share their stamp and go out in the reorder tie order (imu, velocity,
wheel_torque, wheel_speed), serialized beforehand. cg_node takes its mass
from mass_node, as in a vehicle.

Per node:

- latency: receive time of an answer minus the publish time of the IMU
  message it answers (same process clock). mass answers are matched to their
  IMU message by value where the values are those of the offline run, else
  by order; cg answers by order from the end (cg_node answers every IMU
  message once it has a mass);
- dropped: IMU messages without an answer;
- equal to offline: answers equal to :class:`reckf_ros.offline.replay.Replay`
  on the same messages in stamp order. For cg_node the offline replay gives
  the CG estimator the mass of the same IMU sample; live, mass_node's answer
  races the IMU message to cg_node, so cg_node may use the mass one sample
  older: the maximum difference is reported;
- CPU: (utime + stime) from ``/proc/PID/stat`` over the publishing time, as
  a share of one core; RSS slope: least squares over ``/proc/PID/status``
  ``VmRSS`` sampled each second after the first quarter, MB per hour.

``--soak SECONDS``: one run at the first rate for that long (1 h: 3600).
``--floor``: ``floor_node.py`` in the nodes' place (their inputs and outputs,
no estimator): what rclpy and Fast DDS cost alone, the same figures.
The subprocesses are stopped by their PIDs (SIGINT, then SIGKILL after 10 s);
their exit codes and any traceback on stderr are reported. Asserts nothing.
"""
from __future__ import annotations

import argparse
import bisect
import json
import os
import random
import signal
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))
sys.path.insert(0, str(TOP / 'bench'))



def private_domain() -> None:
    """This run's own random ROS domain, on this machine only (at the start of
    :func:`main`: importing the module, as its test does, leaves the environment
    alone)."""
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(0, 232))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)

import numpy as np  # noqa: E402

T_START = 1_700_000_000.0          # stamp time of the first sample, s
VELOCITY_RATE = 100.0              # Hz (at most the IMU rate)
NODES = ('mass_node', 'cg_node')
CLK_TCK = os.sysconf('SC_CLK_TCK')
SPIN_NS = 100_000                  # the publisher busy-waits only the last 0.1 ms of a period


def executable(name: str) -> str:
    exe = Path(sys.executable).parent / name
    return str(exe) if exe.exists() else name


def build_inputs(rate: float, seconds: float):
    """[(topic, stamp ns, rclpy msg)] in stamp and tie order, and the IMU count."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from bench_evaluate import truth_at, P
    from reckf_ros.parameters import DEFAULT_WHEEL_JOINTS
    n = int(round(rate * seconds))
    dt = 1.0 / rate
    every = max(1, int(round(rate / VELOCITY_RATE)))
    rng = np.random.default_rng(3)
    # the drive repeats every 20 s (a soak runs on without leaving its range)
    t_rel = (np.arange(n) * dt) % 20.0 + 5.0
    v, acc, f_front, f_rear, w_f, w_r = truth_at(t_rel)
    torque = np.column_stack([f_front / 2, f_front / 2, f_rear / 2, f_rear / 2]) * P['R'] \
        + (P['J'] * acc / P['R'])[:, None]
    joints = list(DEFAULT_WHEEL_JOINTS)
    out = []
    for k in range(n):
        ns = int(round((T_START + k * dt) * 1e9))
        hdr = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='base_link')
        imu = Imu(header=hdr)
        imu.linear_acceleration.x = float(acc[k] + rng.normal() * 0.15)
        imu.linear_acceleration.z = 9.81
        imu.angular_velocity_covariance[0] = -1.0          # no gyro
        out.append(('imu', ns, imu))
        if k % every == 0:
            vel = TwistStamped(header=hdr)
            vel.twist.linear.x = float(v[k] + rng.normal() * 0.02)
            out.append(('velocity', ns, vel))
        out.append(('wheel_torque', ns, JointState(
            header=hdr, name=joints, effort=[float(x) for x in torque[k] + rng.normal(size=4)])))
        out.append(('wheel_speed', ns, JointState(
            header=hdr, name=joints,
            velocity=[float(x) for x in np.array([w_f[k], w_f[k], w_r[k], w_r[k]])
                      + rng.normal(size=4) * 0.005])))
    return out, n


def offline(inputs):
    """The offline replay's mass and a per IMU message (stamp order = publish order),
    and the estimator exceptions it caught (``Replay.failures``)."""
    from reckf_ros.offline.replay import Replay
    replay = Replay({'initial_mass': 800.0}, {}, keep_traces=False)
    mass, a = [], []

    def on_imu(msg, est, cg_est, height, height_stddev):
        mass.append(est.value if est is not None else None)
        a.append(cg_est.value if cg_est is not None else None)
    replay.on_imu = on_imu
    for topic, ns, msg in inputs:
        replay.feed('/' + topic, ns, msg)
    return mass, a, replay.failures


def proc_cpu_s(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def proc_rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def start_nodes(executor: str, floor_every: int = 0) -> dict:
    """The two nodes; with ``floor_every`` their floor (``floor_node.py``) instead,
    answering every ``floor_every``-th IMU message."""
    procs = {}
    for name in NODES:
        args = [executable(name), '--ros-args', '-p', f'executor:={executor}',
                '--log-level', 'warn']
        if name == 'mass_node':
            args += ['-p', 'initial_mass:=800.0']
        if floor_every:
            args = [sys.executable, str(TOP / 'bench' / 'floor_node.py'), name,
                    str(floor_every)]
        procs[name] = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                       preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                        signal.SIG_DFL))
    return procs


def stop_nodes(procs: dict) -> dict:
    out = {}
    for name, proc in procs.items():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for name, proc in procs.items():
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        err = proc.stderr.read().decode(errors='replace')
        out[name] = {'exit_code': proc.returncode, 'traceback': 'Traceback' in err,
                     'stderr_tail': err[-3000:]}
    return out


def measure(rate: float, seconds: float, executor: str, warmup: int,
            floor: bool = False) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    inputs, n_imu = build_inputs(rate, seconds)
    # the floor answers 0.0 on every `every`-th IMU message (once per filter_rate
    # period, as the nodes do): its own "offline" answers, for the pairing only
    every = max(1, round(rate / 100.0)) if floor else 0
    want_mass, want_a, failures = (
        offline(inputs) if not floor else
        ([0.0 if (k + 1) % every == 0 else None for k in range(n_imu)],) * 2 + ([],))
    plan = [(topic, serialize_message(msg)) for topic, _ns, msg in inputs]
    procs = start_nodes(executor, every)
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node('bench_nodes_driver', context=ctx)
    qos = QoSProfile(depth=1000)
    types = {'imu': Imu, 'velocity': TwistStamped, 'wheel_torque': JointState,
             'wheel_speed': JointState}
    pubs = {t: node.create_publisher(ty, t, qos) for t, ty in types.items()}
    received = {'mass_node': [], 'cg_node': []}          # (perf_counter_ns, value)
    unpack = struct.Struct('<d').unpack_from

    def listener(values):
        return lambda raw: values.append((time.perf_counter_ns(), unpack(raw, 4)[0]))
    subs = [node.create_subscription(Float64, topic, listener(received[name]),
                                     QoSProfile(depth=100000), raw=True)
            for name, topic in (('mass_node', 'mass'), ('cg_node', 'cg/front_axle_distance'))]
    spin_exec = SingleThreadedExecutor(context=ctx)
    spin_exec.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            spin_exec.spin_once(timeout_sec=0.01)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    result = {'rate_hz': rate, 'seconds': seconds, 'executor': executor, 'imu_published': n_imu,
              'floor': floor}
    result['offline_failure_count'] = len(failures)
    result['offline_failures'] = [repr(f) for f in failures[:10]]
    rss = {name: [] for name in NODES}
    try:
        deadline = time.monotonic() + 30.0
        while not (all(p.get_subscription_count() >= 2 for p in pubs.values())
                   and all(s.get_publisher_count() >= 1 for s in subs)):
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if time.monotonic() > deadline or dead:
                raise RuntimeError(f'nodes not discovered within 30 s (exited: {dead})')
            time.sleep(0.05)
        time.sleep(1.0)                # let the endpoints match both ways
        sent = np.zeros(n_imu, dtype=np.int64)
        period_ns = int(round(1e9 / rate))
        cpu0 = {name: proc_cpu_s(p.pid) for name, p in procs.items()}
        t0 = time.perf_counter_ns()
        next_rss, late, k = t0, 0, -1
        publish = {t: p.publish for t, p in pubs.items()}
        for topic, raw in plan:
            if topic == 'imu':
                k += 1
                due = t0 + k * period_ns
                while True:
                    now = time.perf_counter_ns()
                    if now >= due:
                        break
                    # sleep to within SPIN_NS of the due time: a busy wait took a
                    # core of two, and held the GIL from the listener thread
                    # (up to the 5 ms switch interval: latency the nodes did not cause)
                    if due - now > SPIN_NS:
                        time.sleep((due - now - SPIN_NS) / 1e9)
                if now - due > period_ns:
                    late += 1
                if now >= next_rss:
                    for name, p in procs.items():
                        rss[name].append(((now - t0) / 1e9, proc_rss_mb(p.pid)))
                    next_rss = now + 1_000_000_000
                sent[k] = time.perf_counter_ns()
            publish[topic](raw)
        pub_s = (time.perf_counter_ns() - t0) / 1e9
        cpu = {name: (proc_cpu_s(p.pid) - cpu0[name]) / pub_s for name, p in procs.items()}
        last_n, quiet_since = -1, time.monotonic()
        while time.monotonic() - quiet_since < 2.0:
            total = sum(len(v) for v in received.values())
            if total != last_n:
                last_n, quiet_since = total, time.monotonic()
            if all(len(v) >= n_imu for v in received.values()):
                break
            time.sleep(0.05)
    finally:
        stop.set()
        spinner.join(timeout=2.0)
        result['stop'] = stop_nodes(procs)
        spin_exec.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    result.update(publish_wall_s=pub_s, publisher_late_periods=late,
                  publish_rate_hz=n_imu / pub_s)
    result['nodes'] = {
        'mass_node': node_figures(received['mass_node'], want_mass, sent, warmup, by_value=True),
        'cg_node': node_figures(received['cg_node'], want_a, sent, warmup, by_value=False)}
    for name in NODES:
        f = result['nodes'][name]
        f['cpu_share'] = cpu[name]
        f['rss_mb_end'] = rss[name][-1][1] if rss[name] else None
        f['rss_mb_per_h'] = rss_slope(rss[name])
    return result


def rss_slope(samples) -> float | None:
    """MB per hour, least squares over the samples after the first quarter."""
    s = samples[len(samples) // 4:]
    if len(s) < 3:
        return None
    t, m = np.array(s).T
    return float(np.polyfit(t, m, 1)[0] * 3600.0)


def node_figures(received, want, sent, warmup: int, by_value: bool) -> dict:
    """Latency, drops and equality with offline of one node's answers (one per
    IMU message the offline replay answers: with filter_rate, one per period)."""
    answering = [k for k, w in enumerate(want) if w is not None]
    n = len(sent)
    index = []                                     # IMU index of each answer
    if by_value:
        where: dict = {}
        for k in answering:
            where.setdefault(want[k], []).append(k)
        last_k, unmatched = -1, 0
        for _t, value in received:
            k = next((i for i in where.get(value, ()) if i > last_k), None)
            if k is None:
                unmatched += 1
                # an answer that differs: the next IMU message that is answered (with
                # filter_rate one per period, not the next IMU message)
                j = bisect.bisect_right(answering, last_k)
                k = answering[j] if j < len(answering) else last_k + 1
            index.append(min(k, n - 1))
            last_k = k
        kind = 'value' if unmatched == 0 else f'value, {unmatched} by order'
    else:
        index = answering[max(0, len(answering) - len(received)):]   # from the end
        kind = 'order from the end'
    lat = sorted((t - sent[k]) / 1e3 for (t, _v), k in zip(received, index) if k >= warmup)
    diffs = [abs(v - want[k]) for (_t, v), k in zip(received, index) if want[k] is not None]
    equal = sum(1 for d in diffs if d == 0.0)

    def pct(p):
        return lat[min(len(lat) - 1, int(p / 100 * len(lat)))] if lat else None
    return {'answers': len(received), 'dropped': len(answering) - len(received),
            'expected': len(answering), 'matched_by': kind,
            'equal_to_offline': equal, 'compared': len(diffs),
            'max_abs_diff': max(diffs) if diffs else None,
            'latency_us_median': statistics.median(lat) if lat else None,
            'latency_us_p99': pct(99), 'latency_us_max': lat[-1] if lat else None}


def report(r: dict) -> None:
    def f(x, fmt='.0f'):
        return format(x, fmt) if x is not None else 'n/a'
    print(f'{r["rate_hz"]:>5.0f}Hz {r["seconds"]:>5.0f}s {r["executor"]:>15}  '
          + ('FLOOR (no estimator: equal = answered 0.0)  ' if r.get('floor') else '')
          + f'published at {r["publish_rate_hz"]:.0f} Hz ({r["publisher_late_periods"]} late periods)'
          + f'  offline reference: {r.get("offline_failure_count", 0)} estimator exceptions')
    for name in NODES:
        x = r['nodes'][name]
        stop = r['stop'][name]
        print(f'    {name:>9}: cpu {100 * x["cpu_share"]:5.1f} %  latency median '
              f'{f(x["latency_us_median"])} us p99 {f(x["latency_us_p99"])} us max '
              f'{f(x["latency_us_max"])} us  dropped {x["dropped"]}/{x["expected"]}  '
              f'equal to offline {x["equal_to_offline"]}/{x["compared"]} (max diff '
              f'{f(x["max_abs_diff"], ".3g")})  RSS {f(x["rss_mb_end"], ".1f")} MB, '
              f'{f(x["rss_mb_per_h"], ".2f")} MB/h  exit {stop["exit_code"]}'
              + ('  TRACEBACK' if stop['traceback'] else ''))


def main(argv=None) -> int:
    private_domain()
    from bench_core import machine
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--executor', nargs='+', default=['events', 'single_threaded'],
                    choices=['events', 'single_threaded'])
    ap.add_argument('--soak', type=float, metavar='SECONDS',
                    help='one run of this length at the first rate (1 h: 3600)')
    ap.add_argument('--warmup', type=int, default=20, help='first IMU samples left out')
    ap.add_argument('--json', metavar='FILE')
    ap.add_argument('--floor', action='store_true',
                    help='run floor_node.py (the nodes\' I/O, no estimator) in their place')
    args = ap.parse_args(argv)
    runs = ([(args.rates[0], args.soak, ex) for ex in args.executor[:1]] if args.soak else
            [(rate, args.seconds, ex) for rate in args.rates for ex in args.executor])
    res = {'machine': machine(), 'domain_id': os.environ['ROS_DOMAIN_ID'],
           'rmw': os.environ.get('RMW_IMPLEMENTATION', 'default'), 'runs': []}
    print(f'mass_node + cg_node; domain {res["domain_id"]}; {res["machine"]["cpu"]}, '
          f'nproc {res["machine"]["nproc"]}')
    for rate, seconds, executor in runs:
        r = measure(rate, seconds, executor, args.warmup, args.floor)
        res['runs'].append(r)
        report(r)
        if args.json:
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(res, fh, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
