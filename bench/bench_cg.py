"""CG estimator cost per IMU sample, on a bag's inputs held in memory.

    .venv/bin/python bench/bench_cg.py [BAG ...] [--repeats 7] [--algorithm reckf] [--json FILE] [--clock wall|cpu]

Each bag (default: the two fixtures) is read once and turned into the plain
calls cg_node makes (``add_wheel_torque``, ``add_wheel_speed``,
``add_velocity``, ``add_mass``, ``add_imu``); the mass of each IMU sample is
the one a MassEstimator produces on the same bag (as cg_node receives it).
Then, on a fresh ``CGEstimator`` each time, two timed passes:

* all calls: what cg_node pays per IMU sample, its inputs included;
* all calls but ``add_imu``: the inputs alone;

the difference is ``add_imu`` (observer, predict, gates, load inversion,
update, and whatever calibrators run there). Median of ``--repeats``
passes, microseconds per IMU sample. Reports figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))

from reckf_ros.offline import bag_io, protocol  # noqa: E402
from reckf_ros.nodes.conversions import joint_values, stamp_seconds  # noqa: E402
from reckf_ros.estimators import CGEstimator, MassEstimator  # noqa: E402

#: the timer (``--clock``)
CLOCK = [time.perf_counter]


def calls(bag: Path, algorithm: str):
    """(cg params, [(method name, t, value)]) of one bag, the mass from a MassEstimator."""
    mass_p, cg_p = protocol.build_params(bag / 'params.yaml')
    mass_p['algorithm'] = cg_p['algorithm'] = algorithm
    joints = cg_p['wheel_joints']
    mass = MassEstimator(mass_p)
    out = []
    for topic, _t_ns, msg in bag_io.bag_messages(bag):
        if topic in ('/wheel_torque', '/wheel_speed', '/joint_states'):
            t = stamp_seconds(msg.header.stamp)
            if len(msg.effort):
                v = joint_values(msg, joints, 'effort')
                mass.add_wheel_torque(t, v)
                out.append(('add_wheel_torque', t, v))
            if len(msg.velocity):
                v = joint_values(msg, joints, 'velocity')
                mass.add_wheel_speed(t, v)
                out.append(('add_wheel_speed', t, v))
        elif topic == '/velocity':
            t = stamp_seconds(msg.header.stamp)
            v = float(msg.twist.linear.x)
            mass.add_velocity(t, v)
            out.append(('add_velocity', t, v))
        elif topic == '/imu':
            t = stamp_seconds(msg.header.stamp)
            a = float(msg.linear_acceleration.x)
            est = mass.add_imu(t, a)
            out.append(('add_mass', t, est.value))
            out.append(('add_mass_stddev', t, est.stddev))
            out.append(('add_imu', t, a))
    return cg_p, out


def one_pass(params, seq, with_imu: bool) -> float:
    est = CGEstimator(params)
    bound = [(getattr(est, name), t, v) for name, t, v in seq
             if with_imu or name != 'add_imu']
    t0 = CLOCK[0]()
    for fn, t, v in bound:
        fn(t, v)
    return CLOCK[0]() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('bags', nargs='*', default=[str(TOP / 'bags' / 'acceleration'),
                                                 str(TOP / 'bags' / 'deceleration')])
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--algorithm', choices=('reckf', 'ckf'), default='reckf')
    ap.add_argument('--json', metavar='FILE')
    ap.add_argument('--clock', choices=('wall', 'cpu'), default='wall',
                    help='wall: time.perf_counter; cpu: time.process_time (this process '
                         'only: less scatter on a shared machine)')
    args = ap.parse_args(argv)
    CLOCK[0] = time.process_time if args.clock == 'cpu' else time.perf_counter
    report = {'python': platform.python_version(), 'algorithm': args.algorithm, 'bags': {}}
    print(f'{"bag":<28}{"IMU":>8}{"all us/IMU":>13}{"inputs":>9}{"add_imu":>9}')
    for b in args.bags:
        bag = Path(b)
        params, seq = calls(bag, args.algorithm)
        n_imu = sum(1 for name, _, _ in seq if name == 'add_imu')
        full = statistics.median(one_pass(params, seq, True) for _ in range(args.repeats))
        inputs = statistics.median(one_pass(params, seq, False) for _ in range(args.repeats))
        row = {'imu_samples': n_imu, 'all_us': 1e6 * full / n_imu,
               'inputs_us': 1e6 * inputs / n_imu, 'add_imu_us': 1e6 * (full - inputs) / n_imu}
        report['bags'][bag.name] = row
        print(f'{bag.name:<28}{n_imu:>8}{row["all_us"]:>13.1f}{row["inputs_us"]:>9.1f}'
              f'{row["add_imu_us"]:>9.1f}')
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
