"""``estimate`` against a plain rosbags deserialization of the same bag, side by side.

    .venv/bin/python bench/bench_estimate.py [--duration 390] [--long 3600] [--bags 8]
                                             [--repeat 3] [--bag-dir DIR] [--json FILE]
                                             [--bag BAG] [--only-ratio]

On the synthesized drive of ``bench_evaluate.py`` (IMU 100 Hz, wheels 100 Hz,
velocity 50 Hz, truth 10 Hz; written once, cached in ``--bag-dir``):

1. **ratio** on a ``--duration`` s bag (default 390 s, the 6.5 min of issue
   10), alternating ``--repeat`` times: (a) rosbags reading *and
   deserializing every message* of the bag (``Reader.messages`` +
   ``Typestore.deserialize_cdr``), in this process; (b) ``estimate BAG
   --workers 1`` end to end in a fresh subprocess (interpreter start and
   imports included), wall time and peak RSS. Reported: the medians and the
   ratio of the medians, the best of each, and the median of each repeat's
   ratio to the rosbags run beside it (paired: the load cancels best).
2. **where the time goes**, in this process's CPU time (``process_time``:
   less sensitive to other sessions' load than wall time), on the same bag: reading the
   raw bytes; reading + straight decoding (``bag_io.read_decoded``); the
   replay (feeders + both estimators) over the decoded messages in memory;
   the two estimators alone, fed plain floats (their own step, the wheel
   inputs shared as in the replay; the IMU's pitch rate included when it
   has a gyro, as the feeder passes it); the rest of
   ``estimate`` (recording: CSV, output bag, diagnostics) as the difference.
3. **memory** of ``estimate`` on a ``--long`` s drive (default 3600 s) and on
   the short one: peak RSS of each (flat in the bag's length if equal).
4. **scaling**: ``--bags`` copies of a 120 s bag, ``estimate --workers 1``
   against ``--workers 2`` (bags/s of each, and the ratio).
5. cProfile of ``estimate`` on the short bag, by own time.

Reports figures, asserts nothing: the machine is shared (other sessions'
load makes single runs vary by +-30 %), hence the repeats and medians.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))
sys.path.insert(0, str(TOP / 'bench'))

from bench_evaluate import ensure_bag, machine  # noqa: E402

# peak RSS from /proc/self/status VmHWM: getrusage's ru_maxrss survives exec and
# can report the parent's size at fork time instead of the child's own peak
_CHILD = r'''
import json, sys, time
t0 = time.perf_counter()
from reckf_ros.offline.estimate import main
rc = main(sys.argv[1:])
wall = time.perf_counter() - t0
hwm = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM:'))
import resource
own = resource.getrusage(resource.RUSAGE_SELF)
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
cpu = own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime
print(json.dumps({"rc": rc, "wall_s": wall, "cpu_s": cpu, "max_rss_mb": hwm / 1024}))
'''


def run_estimate(args) -> dict:
    """``estimate ARGS`` in a fresh interpreter; wall time (from the start) and peak RSS."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, '-c', _CHILD, *map(str, args)], capture_output=True,
                         text=True, cwd=str(TOP), stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    if out.returncode not in (0, 1):
        raise RuntimeError(out.stdout + out.stderr)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res['process_wall_s'] = wall          # interpreter start included
    return res


def rosbags_deserialize(bag: Path, cpu: bool = False):
    """Seconds (wall; with ``cpu`` also CPU) to read and deserialize every message
    of ``bag`` with rosbags alone, and the message count."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    t0, c0 = time.perf_counter(), time.process_time()
    ts = get_typestore(Stores.ROS2_JAZZY)
    n = 0
    with Reader(bag) as reader:
        for conn, _t, raw in reader.messages():
            ts.deserialize_cdr(raw, conn.msgtype)
            n += 1
    wall, used = time.perf_counter() - t0, time.process_time() - c0
    return (wall, used, n) if cpu else (wall, n)


def breakdown(bag: Path) -> dict:
    from reckf_ros.offline.bag_io import read_decoded, read_raw
    from reckf_ros.nodes.conversions import joint_values, stamp_seconds
    from reckf_ros.estimators import CGEstimator, MassEstimator
    from reckf_ros.offline.protocol import build_params
    from reckf_ros.offline.replay import TOPICS, Replay
    out = {}
    t0 = time.process_time()
    n = sum(1 for _ in read_raw(bag, list(TOPICS)))
    out['read_raw_s'] = time.process_time() - t0
    t0 = time.process_time()
    msgs = [(topic, t_ns, m) for topic, _ty, t_ns, m in read_decoded(bag, list(TOPICS))]
    out['read_decode_s'] = time.process_time() - t0
    out['messages'] = n
    mp, cp = build_params(bag / 'params.yaml', protocol=False)
    r = Replay(mp, cp, keep_traces=False)
    feed = r.feed
    t0 = time.process_time()
    for item in msgs:
        feed(*item)
    out['replay_s'] = time.process_time() - t0
    joints = mp['wheel_joints']
    plain = []
    for topic, _t, m in msgs:
        t = stamp_seconds(m.header.stamp) if hasattr(m, 'header') else 0.0
        if topic == '/imu':
            # the pitch rate too when the IMU has a gyro (as MessageFeeder.imu gives it):
            # the mass estimator's gyro observer is the estimators' own work
            cov = m.angular_velocity_covariance
            rate = m.angular_velocity.y if len(cov) and cov[0] != -1.0 else None
            plain.append((0, t, (m.linear_acceleration.x, rate)))
        elif topic == '/wheel_torque':
            plain.append((1, t, joint_values(m, joints, 'effort')))
        elif topic == '/wheel_speed':
            plain.append((2, t, joint_values(m, joints, 'velocity')))
        elif topic == '/velocity':
            plain.append((3, t, m.twist.linear.x))
    del msgs
    me, ce = MassEstimator(mp), CGEstimator(cp)
    shared = ce.share_wheels_with(me)        # as the replay does: wheel samples fed once
    t0 = time.process_time()
    for k, t, v in plain:
        if k == 0:
            a_x, rate = v
            if rate is not None:
                me.add_pitch_rate(t, rate)
                ce.add_pitch_rate(t, rate)
            e = me.add_imu(t, a_x)
            ce.add_mass(t, e.value)
            ce.add_mass_stddev(t, e.stddev)
            ce.add_imu(t, a_x)
        elif k == 1:
            me.add_wheel_torque(t, v)
            if not shared:
                ce.add_wheel_torque(t, v)
        elif k == 2:
            me.add_wheel_speed(t, v)
            if not shared:
                ce.add_wheel_speed(t, v)
        else:
            me.add_velocity(t, v)
            ce.add_velocity(t, v)
    out['estimators_alone_s'] = time.process_time() - t0
    out['imu_samples'] = sum(1 for k, _t, _v in plain if k == 0)
    return out


def estimate_in_process(bag: Path, out_dir: Path) -> float:
    from reckf_ros.offline.estimate import main
    t0 = time.process_time()
    main([str(bag), '--out', str(out_dir), '--workers', '1'])
    return time.process_time() - t0


def copies(bag: Path, n: int, where: Path) -> list[Path]:
    where.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        dst = where / f'trip{i}'
        if not (dst / 'metadata.yaml').is_file():
            shutil.copytree(bag, dst)
        out.append(dst)
    return out


def more(args, res, bag_dir: Path, work: Path, est) -> None:
    """Parts 3-5: memory on the long drive, scaling over bags, the profile."""
    # 3. memory, flat in the bag's length?
    long_bag, spent = ensure_bag(bag_dir, args.long)
    if spent:
        print(f'  ({long_bag.name} written in {spent:.0f} s)')
    r_long = run_estimate([long_bag, '--out', work / 'long', '--workers', '1'])
    s_long, n_long = rosbags_deserialize(long_bag)
    res['long'] = {'bag': str(long_bag), 'messages': n_long, 'estimate': r_long,
                   'rosbags_deserialize_s': s_long,
                   'ratio': r_long['process_wall_s'] / s_long}
    print(f'{long_bag.name}: estimate {r_long["process_wall_s"]:.1f} s, peak RSS '
          f'{r_long["max_rss_mb"]:.0f} MB (short bag: {max(r["max_rss_mb"] for r in est):.0f}'
          f' MB); rosbags deserialize {s_long:.1f} s; ratio {res["long"]["ratio"]:.2f} x')

    # 4. scaling over bags
    sbag, _ = ensure_bag(bag_dir, args.scaling_duration)
    bags = copies(sbag, args.bags, bag_dir / f'fleet_{int(args.scaling_duration)}s')
    scale = {}
    for workers in (1, 2):
        r = run_estimate([*bags, '--out', work / f'w{workers}', '--workers', workers])
        scale[workers] = r
    same = ((work / 'w1' / 'summary.json').read_bytes()
            == (work / 'w2' / 'summary.json').read_bytes())
    res['scaling'] = {'bags': len(bags), 'bag_s': args.scaling_duration,
                      'load_during': os.getloadavg(),
                      'workers_1_s': scale[1]['process_wall_s'],
                      'workers_2_s': scale[2]['process_wall_s'],
                      'speedup': scale[1]['process_wall_s'] / scale[2]['process_wall_s'],
                      'summary_identical': same}
    print(f'{len(bags)} bags of {args.scaling_duration:.0f} s: --workers 1 '
          f'{scale[1]["process_wall_s"]:.1f} s, --workers 2 {scale[2]["process_wall_s"]:.1f} s:'
          f' {res["scaling"]["speedup"]:.2f} x the throughput; summary.json identical: {same}'
          f' (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)')

    # 5. profile
    from reckf_ros.offline.estimate import main as est_main
    prof = cProfile.Profile()
    prof.enable()
    est_main([str(sbag), '--out', str(work / 'prof'), '--workers', '1'])
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats('tottime').print_stats(25)
    res['profile'] = s.getvalue()
    print('\ncProfile of estimate (by own time):')
    print('\n'.join(s.getvalue().splitlines()[:40]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=390.0, help='bag of the ratio, s')
    ap.add_argument('--long', type=float, default=3600.0, help='bag of the memory figure, s')
    ap.add_argument('--bags', type=int, default=8, help='bags of the scaling figure')
    ap.add_argument('--scaling-duration', type=float, default=120.0)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--bag-dir', default='/tmp/reckf_bench')
    ap.add_argument('--bag', metavar='BAG', help='measure the ratio and the breakdown on '
                    'this bag (e.g. simulate --scenario drive) instead of the synthetic one')
    ap.add_argument('--only-ratio', action='store_true',
                    help='skip the memory, scaling and profile parts')
    ap.add_argument('--json', metavar='FILE')
    args = ap.parse_args(argv)
    res = {'machine': machine(), 'load_before': os.getloadavg()}
    bag_dir = Path(args.bag_dir)
    bag = Path(args.bag) if args.bag else ensure_bag(bag_dir, args.duration)[0]
    work = Path(tempfile.mkdtemp(prefix='bench_estimate_'))
    try:
        # 1. the ratio, alternating
        des, des_cpu, est = [], [], []
        for _ in range(args.repeat):
            s, c, n = rosbags_deserialize(bag, cpu=True)
            des.append(s)
            des_cpu.append(c)
            r = run_estimate([bag, '--out', work / 'ratio', '--workers', '1'])
            est.append(r)
        d_med = statistics.median(des)
        e_med = statistics.median(r['process_wall_s'] for r in est)
        cpu_ratio = statistics.median(r['cpu_s'] for r in est) / statistics.median(des_cpu)
        res['ratio'] = {
            'bag': str(bag), 'messages': n, 'rosbags_deserialize_s': des,
            'rosbags_deserialize_cpu_s': des_cpu,
            'estimate_s': [r['process_wall_s'] for r in est],
            'estimate_cpu_s': [r['cpu_s'] for r in est],
            'estimate_peak_rss_mb': [r['max_rss_mb'] for r in est],
            'median_ratio': e_med / d_med, 'median_cpu_ratio': cpu_ratio,
            'best_ratio': min(r['process_wall_s'] for r in est) / min(des),
            # each repeat's estimate over the rosbags run just before it: the two
            # see about the same load of a shared machine, which then cancels
            'median_paired_cpu_ratio': statistics.median(
                r['cpu_s'] / c for r, c in zip(est, des_cpu)),
            'median_paired_ratio': statistics.median(
                r['process_wall_s'] / d for r, d in zip(est, des)),
            'load_after': os.getloadavg()}
        runs_d = ', '.join(f'{x:.2f}' for x in des)
        runs_e = ', '.join(f'{r["process_wall_s"]:.2f}' for r in est)
        rss = max(r['max_rss_mb'] for r in est)
        print(f'bag {bag.name}: {n} messages')
        print(f'  rosbags read + deserialize: median {d_med:.2f} s (runs {runs_d})')
        print(f'  estimate --workers 1:       median {e_med:.2f} s (runs {runs_e}), '
              f'peak RSS {rss:.0f} MB')
        print(f'  ratio: median {res["ratio"]["median_ratio"]:.2f} x, best '
              f'{res["ratio"]["best_ratio"]:.2f} x; CPU time: median {cpu_ratio:.2f} x '
              f'(estimate {statistics.median(r["cpu_s"] for r in est):.2f} s, rosbags '
              f'{statistics.median(des_cpu):.2f} s)')
        print(f'  paired (each repeat against the rosbags run beside it): median '
              f'{res["ratio"]["median_paired_ratio"]:.2f} x wall, '
              f'{res["ratio"]["median_paired_cpu_ratio"]:.2f} x CPU; load average '
              f'{res["load_before"][0]:.2f} before, {res["ratio"]["load_after"][0]:.2f} after')

        # 2. where the time goes
        b = breakdown(bag)
        b['estimate_in_process_s'] = estimate_in_process(bag, work / 'inproc')
        b['rosbags_deserialize_cpu_s'] = rosbags_deserialize(bag, cpu=True)[1]
        b['recording_s'] = b['estimate_in_process_s'] - b['read_decode_s'] - b['replay_s']
        b['feeding_s'] = b['replay_s'] - b['estimators_alone_s']
        res['breakdown'] = b
        per = 1e6 / b['imu_samples']
        print(f'  where the time goes (CPU time; {b["imu_samples"]} IMU samples; '
              f'µs per IMU sample):')
        for key, label in (('read_raw_s', 'reading the raw bytes (rosbags Reader)'),
                           ('read_decode_s', 'reading + straight CDR decoding'),
                           ('estimators_alone_s', 'the two estimators alone (plain floats)'),
                           ('feeding_s', 'feeding (MessageFeeder, routing, guards)'),
                           ('recording_s', 'recording (CSV, output bag, diagnostics)'),
                           ('estimate_in_process_s', 'estimate in process, total'),
                           ('rosbags_deserialize_cpu_s', 'rosbags read + deserialize, for scale')):
            print(f'    {label:45s} {b[key]:6.2f} s  {b[key] * per:7.1f}')

        if not args.only_ratio:
            more(args, res, bag_dir, work, est)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    res['load_after'] = os.getloadavg()
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2, default=str), encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
