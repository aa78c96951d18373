"""RECKF against CKF where the noise is not what the filter is told (issue 16).

    .venv/bin/python bench/bench_robust.py [--seeds 1,2,3] [--factor 3] [--tail 0.05]

Each fixture bag's accelerometer gets extra white noise up to ``factor``
times the configured ``accel_noise_stddev`` (the bag already carries 0.15
m/s^2) and, on a ``tail`` share of its samples, a Student-t (nu = 2) error of
3 x that size; both filters run under the evaluation protocol on the same
perturbed messages. Prints per run the mass RMSE, its extremes, the final
error and the share of estimates after 5 s whose truth lies within 2 sigma.
"""
from __future__ import annotations

import argparse
import copy
import math
from pathlib import Path

import numpy as np

from reckf_ros.offline import metrics
from reckf_ros.offline.bag_io import bag_messages
from reckf_ros.offline.protocol import build_params
from reckf_ros.offline.replay import TRUTH_MASS, replay

TOP = Path(__file__).resolve().parents[1]
BAG_NOISE = 0.15            # m/s^2, the fixtures' own accelerometer noise (truth.yaml)


def perturbed(bag, seed: int, factor: float, tail: float, told: float, nu: float = 2.0):
    rng = np.random.default_rng(seed)
    extra = math.sqrt(max((factor * told) ** 2 - BAG_NOISE ** 2, 0.0))
    out = []
    for topic, t, msg in bag_messages(bag):
        if topic == '/imu':
            msg = copy.deepcopy(msg)
            e = rng.normal(0.0, extra)
            if rng.random() < tail:
                e += 3.0 * factor * told * rng.standard_t(nu)
            msg.linear_acceleration.x += e
        out.append((topic, t, msg))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--seeds', default='1,2,3')
    p.add_argument('--factor', type=float, default=3.0)
    p.add_argument('--tail', type=float, default=0.05)
    args = p.parse_args(argv)
    totals = {'ckf': 0.0, 'reckf': 0.0}
    for name in ('acceleration', 'deceleration'):
        bag = TOP / 'bags' / name
        mass_p, cg_p = build_params(bag / 'params.yaml')
        for seed in map(int, args.seeds.split(',')):
            msgs = perturbed(bag, seed, args.factor, args.tail, mass_p['accel_noise_stddev'])
            for alg in ('ckf', 'reckf'):
                m = replay(msgs, mass_p, cg_p, alg)
                tr = m.mass
                truth = m.truth_at(TRUTH_MASS, tr.t)
                rmse = metrics.rmse(tr.value, truth)
                cov = metrics.coverage(tr.t, tr.value, tr.stddev, truth, m.t0)
                totals[alg] += rmse
                print(f'{name:13s} seed {seed} {alg:5s} mass RMSE {rmse:7.1f} kg, '
                      f'min {tr.value.min():6.0f} max {tr.value.max():6.0f}, '
                      f'final {tr.value[-1] - truth[-1]:+6.1f} kg, in 2 sigma {cov:.2f}')
    print(f'sum of RMSE: CKF {totals["ckf"]:.1f} kg, RECKF {totals["reckf"]:.1f} kg, '
          f'ratio {totals["reckf"] / totals["ckf"]:.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
