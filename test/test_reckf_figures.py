"""RECKF against CKF (docs/validation.md 'RECKF against CKF', README), pinned.

Mass RMSE under the evaluation protocol, both filters on the same messages:
the fixtures with the IMU noise 3 x the configured sigma plus 5 % Student-t
errors (bench/bench_robust.py, seeds 1-3), and `noisy_imu` seeds 1-5 (a
Gaussian noise 5 x the told one). Limits: the measured ratios plus 0.01.
"""
from pathlib import Path

import numpy as np

from reckf_ros.offline import metrics
from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.protocol import build_params
from reckf_ros.offline.replay import TRUTH_MASS, replay

from load_file import module_from_file

TOP = Path(__file__).resolve().parents[1]


def _bench_robust():
    return module_from_file('bench_robust', TOP / 'bench' / 'bench_robust.py')


def test_reckf_gains_on_heavy_tails():
    """0.802 x the CKF's RMSE summed; no published mass above 3 x the truth."""
    bench = _bench_robust()
    totals = {'ckf': 0.0, 'reckf': 0.0}
    for name in ('acceleration', 'deceleration'):
        bag = TOP / 'bags' / name
        mass_p, cg_p = build_params(bag / 'params.yaml')
        for seed in (1, 2, 3):
            msgs = bench.perturbed(bag, seed, 3.0, 0.05, mass_p['accel_noise_stddev'])
            for alg in totals:
                res = replay(msgs, mass_p, cg_p, alg)
                tr = res.mass
                truth = res.truth_at(TRUTH_MASS, tr.t)
                totals[alg] += metrics.rmse(tr.value, truth)
                if alg == 'reckf':
                    assert 0.0 < tr.value.min() and tr.value.max() < 3.0 * truth.max()
    assert totals['reckf'] <= 0.812 * totals['ckf'], totals


def test_reckf_no_worse_with_a_noise_heavier_than_told(sim_bag):
    """noisy_imu seeds 1-5: 0.99 x the CKF's RMSE summed (1.10 x before Eq. S9)."""
    totals = {'ckf': 0.0, 'reckf': 0.0}
    for seed in range(1, 6):
        res = evaluate_bag(sim_bag('noisy_imu', '--seed', str(seed)))
        for alg in totals:
            r = res[alg]
            truth = r.truth_at(TRUTH_MASS, r.mass.t)
            totals[alg] += float(np.sqrt(np.mean((r.mass.value - truth) ** 2)))
    assert totals['reckf'] <= 1.0 * totals['ckf'], totals
