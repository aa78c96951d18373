"""filter_rate at a 1 kHz input against the 100 Hz fixture (issue 17 item 2).

    .venv/bin/python bench/bench_filter_rate.py [--scenario acceleration] [--seed 1]

Simulates the scenario twice with the same seed, the IMU and the wheel
JointStates sampled at 100 Hz (the fixture's rates) and at 1 kHz (same
noise per sample, so the 1 kHz bag carries ten times the samples), and runs
`evaluate`'s replay (RECKF, the evaluation protocol) over each with
`filter_rate` 100 Hz and 0 (every IMU message). Prints the mass and a RMSE,
final errors, and the number of estimates.
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from reckf_ros import simulate
from reckf_ros.offline import metrics
from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.sim import get


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--scenario', default='acceleration')
    p.add_argument('--seed', type=int, default=1)
    args = p.parse_args(argv)
    base = get(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (100.0, 1000.0):
            sensors = dataclasses.replace(base.sensors, imu_rate=rate, wheel_rate=rate)
            bag = Path(tmp) / f'{args.scenario}_{int(rate)}hz'
            simulate.generate(base.with_(sensors=sensors), bag, seed=args.seed)
            for filter_rate in (100.0, 0.0):
                t0 = time.process_time()
                res = evaluate_bag(bag, algorithms=('reckf',),
                                   sets={'filter_rate': filter_rate})['reckf']
                cpu = time.process_time() - t0
                s = metrics.summarize(res)
                print(f'input {rate:6.0f} Hz, filter_rate {filter_rate:5.0f}: '
                      f'{len(res.mass):6d} estimates, mass RMSE {s["mass_rmse_kg"]:6.2f} kg '
                      f'final {s["mass_final_error_kg"]:+6.2f} kg, a RMSE '
                      f'{s["front_axle_distance_rmse_m"]:.4f} m final '
                      f'{s["front_axle_distance_final_error_m"]:+.4f} m, {cpu:.1f} s CPU')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
