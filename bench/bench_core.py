"""Core step time (predict + update) of CKF and RECKF against FilterPy's CKF.

    .venv/bin/python bench/bench_core.py [--steps 20000] [--blocks 40] [--json FILE]

Same model, same data, same process. n = 1 is the paper's mass model

    f(x) = x,   h(m, u) = (u0 - 0.5 * 1.206 * 0.30 * 2.2 * u1^2) / m - 9.81 * 0.012

(u = [total tyre force, speed]); n = 2 adds an accelerometer offset b to the
state, x = [m, b], h = (u0 - drag) / m - g f_roll + b (nonlinear in m).
FilterPy's ``CubatureKalmanFilter`` takes ``hx(x, *hx_args)`` and
``fx(x, dt, *fx_args)``; u goes in through ``hx_args``.

Each figure is the median over ``--blocks`` blocks of the mean step time of
``--steps / --blocks`` consecutive steps, in microseconds. Also reported: one
MassEstimator.add_imu (predict + gating + update + bookkeeping, what a node
and evaluate pay per IMU sample), and that ours and FilterPy's CKF agree.
Reports figures, asserts nothing about time.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

from reckf_ros.filters import CKF, RECKF

RHO_CDA = 0.5 * 1.206 * 0.30 * 2.2
G_F = 9.81 * 0.012


def hx1(x, u):
    return np.array([(u[0] - RHO_CDA * u[1] * u[1]) / x[0] - G_F])


def hx2(x, u):
    return np.array([(u[0] - RHO_CDA * u[1] * u[1]) / x[0] - G_F + x[1]])


def fx(x, u):
    return x


def data(steps: int, n: int, seed: int = 1):
    """(u, z) pairs of a drive with varying force; true m = 1270, b = 0.05."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * 0.01
    force = 2000.0 + 1500.0 * np.sin(0.2 * t)
    v = 5.0 + 0.0005 * np.cumsum(force) / 1270.0 * 0.01 * 100
    u = np.column_stack([force, v])
    truth = np.array([1270.0, 0.05])
    h = hx1 if n == 1 else hx2
    z = np.array([h(truth[:n], ui)[0] for ui in u]) + rng.normal(size=steps) * 0.15
    return u, z.reshape(-1, 1)


def setup(n: int):
    x0 = np.array([800.0, 0.0])[:n]
    P0 = np.diag([250.0 ** 2, 0.1 ** 2])[:n, :n]
    Q = np.diag([0.5 ** 2 * 0.01, 1e-6 ** 2 + 1e-8])[:n, :n]
    R = np.array([[0.1 ** 2]])
    return x0, P0, Q, R


#: RECKF's bound r per model. One r for every state (r^-2 I): 150 suits m (kg);
#: with x = [m, b] it sends about 1 step in 10 to the fallback (and sigma_m to
#: 4x the CKF's), so n = 2 is timed at r = 1e4: robust term on, no fallback.
R_BOUND = {1: 150.0, 2: 1.0e4}


def make_ours(cls, n):
    x0, P0, Q, R = setup(n)
    kw = {'rho': 1.5, 'r': R_BOUND[n]} if cls is RECKF else {}
    f = cls(fx, hx1 if n == 1 else hx2, x0, P0, Q, R, **kw)

    def step(u, z):
        f.predict()
        f.update(z, u)
    return f, step


def make_filterpy(n):
    from filterpy.kalman import CubatureKalmanFilter
    x0, P0, Q, R = setup(n)
    h = hx1 if n == 1 else hx2
    f = CubatureKalmanFilter(dim_x=n, dim_z=1, dt=0.01, hx=lambda x, u: h(x, u),
                             fx=lambda x, dt: x)
    f.x, f.P, f.Q, f.R = x0.copy(), P0.copy(), Q.copy(), R.copy()

    def step(u, z):
        f.predict()
        f.update(z, hx_args=(u,))
    return f, step


def time_steps(step, u, z, blocks: int) -> float:
    """Median over blocks of the mean step time, microseconds."""
    steps = len(u)
    per = max(1, steps // blocks)
    out = []
    us, zs = list(u), list(z)
    for b in range(blocks):
        lo = b * per
        t0 = time.perf_counter()
        for i in range(lo, lo + per):
            step(us[i], zs[i])
        out.append((time.perf_counter() - t0) / per * 1e6)
    return statistics.median(out)


def mass_estimator_step(steps: int, blocks: int) -> dict:
    """Per-IMU work of a node/evaluate: wheel torque + wheel speed + velocity + add_imu.

    Inputs fresh at every sample (100 Hz), so every sample updates. Returns
    microseconds for the whole sample and for ``add_imu`` alone.
    """
    from reckf_ros.estimators import MassEstimator
    est = MassEstimator({'initial_mass': 800.0})
    rng = np.random.default_rng(2)
    per = max(1, steps // blocks)
    t, omega = 100.0, 20.0
    total, imu_only = [], []
    for b in range(blocks + 1):
        noise = rng.normal(size=per) * 0.15
        t_imu = 0.0
        t_start = time.perf_counter()
        for i in range(per):
            t += 0.01
            omega += 0.005
            est.add_wheel_torque(t, [155.0, 155.0, 155.0, 155.0])
            est.add_wheel_speed(t, [omega, omega, omega, omega])
            est.add_velocity(t, omega * 0.31)
            t1 = time.perf_counter()
            est.add_imu(t, 1.45 + noise[i])
            t_imu += time.perf_counter() - t1
        if b:                                  # block 0 warms up
            total.append((time.perf_counter() - t_start) / per * 1e6)
            imu_only.append(t_imu / per * 1e6)
    return {'sample_us': statistics.median(total), 'add_imu_us': statistics.median(imu_only),
            'updated_fraction': est.updates / ((blocks + 1) * per)}


def machine() -> dict:
    cpu = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as fh:
            for line in fh:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import subprocess
        top = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        rev = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=top,
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               cwd=top, capture_output=True, text=True).stdout.strip()
        rev += ' + uncommitted changes' if dirty else ''
    except OSError:
        rev = 'unknown'
    return {'nproc': os.cpu_count(), 'cpu': cpu, 'python': platform.python_version(),
            'git': rev,
            'numpy': np.__version__, 'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}


def run(steps: int = 20000, blocks: int = 40) -> dict:
    import filterpy
    rows = []
    for n in (1, 2):
        u, z = data(steps, n)
        fp, fp_step = make_filterpy(n)
        t_fp = time_steps(fp_step, u, z, blocks)
        ours = {}
        for name, cls in (('CKF', CKF), ('RECKF', RECKF)):
            f, step = make_ours(cls, n)
            ours[name] = (time_steps(step, u, z, blocks), f)
        # agreement: our CKF and FilterPy's CKF, same data, from the same start
        f1, s1 = make_ours(CKF, n)
        f2, s2 = make_filterpy(n)
        diff = 0.0
        for ui, zi in zip(u[:2000], z[:2000]):
            s1(ui, zi)
            s2(ui, zi)
            m2 = float(np.ravel(f2.x)[0])
            diff = max(diff, abs(float(f1.x[0]) - m2) / abs(m2))
        for name, (t_us, f) in ours.items():
            rows.append({'n': n, 'filter': name, 'us_per_step': t_us,
                         'filterpy_ckf_us_per_step': t_fp, 'ratio_ours_to_filterpy': t_us / t_fp,
                         'speedup_vs_filterpy': t_fp / t_us,
                         'final_mass': float(f.x[0])})
        rows.append({'n': n, 'filter': 'filterpy CKF', 'us_per_step': t_fp,
                     'filterpy_ckf_us_per_step': t_fp, 'ratio_ours_to_filterpy': 1.0,
                     'speedup_vs_filterpy': 1.0, 'final_mass': float(np.ravel(fp.x)[0]),
                     'max_rel_diff_ckf_vs_filterpy': diff})
    est = mass_estimator_step(steps, blocks)
    return {'machine': machine(), 'filterpy': filterpy.__version__, 'steps': steps,
            'blocks': blocks, 'rows': rows, 'mass_estimator': est}


def table(res: dict) -> str:
    m = res['machine']
    lines = [f'core step (predict + update), median of {res["blocks"]} blocks, '
             f'{res["steps"]} steps; {m["cpu"]}, nproc {m["nproc"]}, Python {m["python"]}, '
             f'numpy {m["numpy"]}, filterpy {res["filterpy"]}, {m["date"]}, git {m["git"]}',
             f'{"n":>2}  {"filter":<14}{"us/step":>10}{"ours/filterpy":>15}{"speed-up":>10}'
             f'{"m after run":>13}']
    for r in res['rows']:
        lines.append(f'{r["n"]:>2}  {r["filter"]:<14}{r["us_per_step"]:>10.1f}'
                     f'{r["ratio_ours_to_filterpy"]:>15.3f}{r["speedup_vs_filterpy"]:>9.2f}x'
                     f'{r["final_mass"]:>13.2f}')
        if 'max_rel_diff_ckf_vs_filterpy' in r:
            lines.append(f'    our CKF vs FilterPy CKF, first 2000 steps: max relative '
                         f'difference of m {r["max_rel_diff_ckf_vs_filterpy"]:.2e}')
    e = res['mass_estimator']
    lines.append(f'MassEstimator per IMU sample (3 inputs + add_imu): {e["sample_us"]:.1f} us, '
                 f'of which add_imu {e["add_imu_us"]:.1f} us; updates at '
                 f'{100 * e["updated_fraction"]:.0f} % of samples')
    return '\n'.join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--steps', type=int, default=20000)
    p.add_argument('--blocks', type=int, default=40)
    p.add_argument('--json', metavar='FILE')
    args = p.parse_args(argv)
    res = run(args.steps, args.blocks)
    print(table(res))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
