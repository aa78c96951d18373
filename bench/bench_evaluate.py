"""evaluate throughput (IMU samples/s) and peak memory on a long bag, and a profile.

    .venv/bin/python bench/bench_evaluate.py [--duration 3600] [--bag-dir DIR]
                                             [--profile-seconds 120] [--json FILE]

The scenarios of ``simulate`` are the paper's short manoeuvres (12 s, 8 s), so
the long drive is synthesized here, vectorized and exactly on the filters'
models (Eq. 1-7 corrected, linear tyres, no pitch): a speed that swings
15 +/- 8 m/s with a 60 s period (driving and braking, with force zero
crossings the gating skips), the fixtures' rates (IMU 100 Hz, wheels 100 Hz
3 ms later, velocity 50 Hz, truth 10 Hz) and noise. It is written once with
``bag_io.write_bag`` (cached in ``--bag-dir``) and then measured:

1. ``evaluate BAG --algorithm ckf|reckf|both`` end to end, each in a fresh
   subprocess: wall time, IMU samples/s of the bag, peak RSS (``getrusage``);
2. in process: reading + deserializing alone, and ``replay`` alone over
   in-memory messages (no bag), in IMU samples/s (``--algorithm``);
3. cProfile of ``replay`` over the first ``--profile-seconds`` of the drive.

Reports figures, asserts nothing. The drive is for throughput, not accuracy:
its tyres obey F_x = C_x s F_z for the force *from torque*, while the CG
estimator (like the simulator) counts the rolling resistance in that force,
so a ends about 3 cm off here.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP))

from reckf_ros import models, parameters  # noqa: E402

P = dict(m=1270.0, a=1.015, L=2.91, h=0.55, R=0.31, J=1.2, g=9.81, Cx=28.0,
         cd=0.30, area=2.2, rho=1.206, froll=0.012)
START_NS = 1_700_000_000 * 1_000_000_000


def truth_at(t):
    """Speed, acceleration, axle forces, wheel speeds/accels at times t (s), vectorized."""
    w = 2 * np.pi / 60.0
    v = 15.0 + 8.0 * np.sin(w * t)
    acc = 8.0 * w * np.cos(w * t)
    drag = 0.5 * P['rho'] * P['cd'] * P['area'] * v * np.abs(v)
    force = P['m'] * (acc + P['g'] * P['froll']) + drag
    f_zf, f_zr = models.axle_loads(P['m'], P['a'], acc, P['L'], P['h'], P['g'])
    f_front = force * f_zf / (P['m'] * P['g'])
    f_rear = force - f_front
    s_f, s_r = f_front / (P['Cx'] * f_zf), f_rear / (P['Cx'] * f_zr)

    def omega(s):
        return np.where(force >= 0, v / (1.0 - s), v * (1.0 + s)) / P['R']
    return v, acc, f_front, f_rear, omega(s_f), omega(s_r)


def synth_samples(duration: float, seed: int = 1) -> dict:
    """``bag_io.write_bag`` input for a long drive on the filters' models."""
    rng = np.random.default_rng(seed)
    out = {}
    k = np.arange(int(round(duration * 100)))
    t_imu = k * 0.01
    _, acc, *_ = truth_at(t_imu)
    n = len(k)
    out['imu'] = dict(t_ns=START_NS + k * 10_000_000, ax=acc + rng.normal(size=n) * 0.15,
                      ay=rng.normal(size=n) * 0.15, az=9.81 + rng.normal(size=n) * 0.15)
    t_w = t_imu + 0.003
    v, acc_w, f_front, f_rear, w_f, w_r = truth_at(t_w)
    wheel_accel = acc_w / P['R']
    torque = np.column_stack([f_front / 2, f_front / 2, f_rear / 2, f_rear / 2]) * P['R'] \
        + (P['J'] * wheel_accel)[:, None]
    omegas = np.column_stack([w_f, w_f, w_r, w_r])
    t_ns_w = START_NS + k * 10_000_000 + 3_000_000
    out['wheel_torque'] = dict(t_ns=t_ns_w, effort=torque + rng.normal(size=(n, 4)) * 1.0)
    out['wheel_speed'] = dict(t_ns=t_ns_w, velocity=omegas + rng.normal(size=(n, 4)) * 0.005)
    kv = k[::2]
    v_v, *_ = truth_at(kv * 0.01)
    out['velocity'] = dict(t_ns=START_NS + kv * 10_000_000,
                           vx=v_v + rng.normal(size=len(kv)) * 0.02)
    kt = k[::10]
    out['ground_truth/mass'] = dict(t_ns=START_NS + kt * 10_000_000,
                                    data=np.full(len(kt), P['m']))
    out['ground_truth/front_axle_distance'] = dict(t_ns=START_NS + kt * 10_000_000,
                                                   data=np.full(len(kt), P['a']))
    return out


def params_file_text() -> str:
    values = {node: parameters.defaults(node) for node in parameters.BOTH}
    return parameters.params_yaml(values, header='bench_evaluate synthetic long drive '
                                                 '(vehicle = the parameter defaults)')


def ensure_bag(bag_dir: Path, duration: float) -> tuple[Path, float]:
    from reckf_ros.offline.bag_io import write_bag
    bag = bag_dir / f'drive_{int(duration)}s'
    spent = 0.0
    if not (bag / 'metadata.yaml').is_file():
        bag_dir.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        write_bag(bag, synth_samples(duration))
        spent = time.perf_counter() - t0
    # always today's parameter defaults (the cached bag may predate a tuning change)
    (bag / 'params.yaml').write_text(params_file_text(), encoding='utf-8')
    return bag, spent


_CHILD = r'''
import json, resource, sys, time
t0 = time.perf_counter()
from reckf_ros.offline.evaluate import main
rc = main(sys.argv[1:])
wall = time.perf_counter() - t0
print(json.dumps({"rc": rc, "wall_s": wall,
                  "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
'''


def run_evaluate(bag: Path, algorithm: str) -> dict:
    out = subprocess.run([sys.executable, '-c', _CHILD, str(bag), '--algorithm', algorithm,
                          '--json', os.devnull], capture_output=True, text=True, check=True,
                         cwd=str(TOP))
    lines = out.stdout.strip().splitlines()
    res = json.loads(lines[-1])
    res['table'] = '\n'.join(lines[:-1])
    return res


def machine() -> dict:
    sys.path.insert(0, str(TOP / 'bench'))
    from bench_core import machine as m
    return m()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=3600.0, help='drive length, s')
    ap.add_argument('--bag-dir', default='/tmp/reckf_bench', help='where the bag is cached')
    ap.add_argument('--profile-seconds', type=float, default=120.0)
    ap.add_argument('--algorithm', choices=('ckf', 'reckf'), default='ckf',
                    help='filter of the in-process replay and profile (default ckf)')
    ap.add_argument('--json', metavar='FILE')
    args = ap.parse_args(argv)
    from reckf_ros.offline.bag_io import build_messages
    from reckf_ros.offline.bag_io import bag_messages
    from reckf_ros.offline.replay import replay
    from reckf_ros.offline import metrics

    res = {'machine': machine(), 'duration_s': args.duration}
    bag, write_s = ensure_bag(Path(args.bag_dir), args.duration)
    n_imu = int(round(args.duration * 100))
    res.update(bag=str(bag), imu_samples=n_imu, bag_write_s=write_s,
               bag_size_mb=sum(f.stat().st_size for f in bag.iterdir()) / 1e6)
    print(f'bag {bag}: {n_imu} IMU samples, {res["bag_size_mb"]:.0f} MB'
          + (f' (written in {write_s:.0f} s)' if write_s else ' (cached)'))

    for alg in ('ckf', 'reckf', 'both'):
        r = run_evaluate(bag, alg)
        r['imu_samples_per_s'] = n_imu / r['wall_s']     # per pass over the bag
        res[f'evaluate_{alg}'] = r
        print(f'evaluate --algorithm {alg}: {r["wall_s"]:.1f} s wall, '
              f'{r["imu_samples_per_s"]:,.0f} IMU samples/s, '
              f'peak RSS {r["max_rss_mb"]:.0f} MB')
        print('  ' + r['table'].replace('\n', '\n  '))

    t0 = time.perf_counter()
    count = sum(1 for _ in bag_messages(bag))
    read_s = time.perf_counter() - t0
    res['read_deserialize'] = {'s': read_s, 'messages': count,
                               'imu_samples_per_s': n_imu / read_s}
    print(f'read + deserialize only: {read_s:.1f} s for {count} messages '
          f'({n_imu / read_s:,.0f} IMU samples/s)')

    samples = synth_samples(args.duration)
    msgs = build_messages(samples)
    del samples
    from reckf_ros.offline.protocol import build_params
    mass_p, cg_p = build_params(bag / 'params.yaml')     # as evaluate: the protocol
    t0 = time.perf_counter()
    result = replay(msgs, mass_p, cg_p, args.algorithm)
    replay_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    scores = metrics.summarize(result)
    metrics_s = time.perf_counter() - t0
    res['replay_only'] = {'s': replay_s, 'imu_samples_per_s': n_imu / replay_s,
                          'metrics_s': metrics_s, 'scores': scores,
                          'mass_updates': result.mass_estimator.updates,
                          'cg_updates': result.cg_estimator.updates}
    print(f'replay only (in-memory messages, {args.algorithm}): {replay_s:.1f} s '
          f'({n_imu / replay_s:,.0f} IMU samples/s); metrics {metrics_s * 1e3:.0f} ms; '
          f'updates mass {result.mass_estimator.updates}, a {result.cg_estimator.updates}')
    print('  scores: ' + ', '.join(f'{k} {v:.4g}' if v is not None else f'{k} None'
                                   for k, v in scores.items()))
    del result

    n_prof = int(args.profile_seconds * 100)
    cut = next(i for i, (topic, t_ns, _) in enumerate(msgs)
               if t_ns >= START_NS + n_prof * 10_000_000)
    part = msgs[:cut]
    prof = cProfile.Profile()
    prof.enable()
    replay(part, mass_p, cg_p, args.algorithm)
    prof.disable()
    s = io.StringIO()
    st = pstats.Stats(prof, stream=s)
    st.sort_stats('tottime').print_stats(22)
    text = s.getvalue()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats('cumulative').print_stats(30)
    res['profile_tottime'] = text
    res['profile_cumulative'] = s.getvalue()
    print(f'\ncProfile of replay over {args.profile_seconds:.0f} s ({n_prof} IMU samples), '
          f'by own time:')
    print('\n'.join(text.splitlines()[:45]))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(res, fh, indent=2, default=str)
    return 0


if __name__ == '__main__':
    sys.exit(main())
