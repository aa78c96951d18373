"""Mass estimator cost per IMU sample, on a bag's inputs held in memory.

    .venv/bin/python bench/bench_mass.py [BAG ...] [--repeats 5] [--algorithm reckf] [--clock wall|cpu]

Each bag (default: the two fixtures) is read once and turned into the plain
calls mass_node makes (``add_wheel_torque``, ``add_wheel_speed``,
``add_velocity``, ``add_pitch_rate`` when the IMU has a gyro, ``add_imu``);
then, on a fresh ``MassEstimator`` each time, one timed pass over all calls:
what mass_node pays per IMU sample, its inputs included (spike checks,
observers, predict, gate, update). Median of ``--repeats`` passes,
microseconds per IMU sample. Reports figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))

from reckf_ros.offline import bag_io, protocol  # noqa: E402
from reckf_ros.nodes.conversions import joint_values, stamp_seconds  # noqa: E402
from reckf_ros.estimators import MassEstimator  # noqa: E402

#: the timer (``--clock``)
CLOCK = [time.perf_counter]


def calls(bag: Path, algorithm: str):
    mass_p, _ = protocol.build_params(bag / 'params.yaml')
    mass_p['algorithm'] = algorithm
    joints = mass_p['wheel_joints']
    out = []
    for topic, _t_ns, msg in bag_io.bag_messages(bag):
        if topic in ('/wheel_torque', '/wheel_speed', '/joint_states'):
            t = stamp_seconds(msg.header.stamp)
            if len(msg.effort):
                out.append(('add_wheel_torque', t, joint_values(msg, joints, 'effort')))
            if len(msg.velocity):
                out.append(('add_wheel_speed', t, joint_values(msg, joints, 'velocity')))
        elif topic == '/velocity':
            out.append(('add_velocity', stamp_seconds(msg.header.stamp),
                        float(msg.twist.linear.x)))
        elif topic == '/imu':
            t = stamp_seconds(msg.header.stamp)
            if msg.angular_velocity_covariance[0] != -1.0:
                out.append(('add_pitch_rate', t, float(msg.angular_velocity.y)))
            out.append(('add_imu', t, float(msg.linear_acceleration.x)))
    return mass_p, out


def run_once(params, seq) -> float:
    est = MassEstimator(params)
    bound = [(getattr(est, name), t, v) for name, t, v in seq if hasattr(est, name)]
    t0 = CLOCK[0]()
    for f, t, v in bound:
        f(t, v)
    return CLOCK[0]() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bags', nargs='*', default=[str(TOP / 'bags' / 'acceleration'),
                                                str(TOP / 'bags' / 'deceleration')])
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--algorithm', default='reckf')
    ap.add_argument('--clock', choices=('wall', 'cpu'), default='wall',
                    help='wall: time.perf_counter; cpu: time.process_time (this process '
                         'only: less scatter on a shared machine)')
    a = ap.parse_args(argv)
    CLOCK[0] = time.process_time if a.clock == 'cpu' else time.perf_counter
    for bag in a.bags:
        params, seq = calls(Path(bag), a.algorithm)
        n_imu = sum(1 for name, _, _ in seq if name == 'add_imu')
        times = [run_once(params, seq) for _ in range(a.repeats)]
        print(f'{Path(bag).name}: {statistics.median(times) / n_imu * 1e6:.1f} us per IMU '
              f'sample ({n_imu} samples, {a.algorithm}, median of {a.repeats})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
