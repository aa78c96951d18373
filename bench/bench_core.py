"""Core step time (predict + update) of CKF and RECKF against FilterPy's CKF.

    .venv/bin/python bench/bench_core.py [--steps 20000] [--blocks 40] [--json FILE]

Same model, same data, same process, one run. Two models:

* ``mass`` (n = 1, 2): the paper's mass model

      f(x) = x,   h(m, u) = (u0 - 0.5 * 1.206 * 0.30 * 2.2 * u1^2) / m - 9.81 * 0.012

  (u = [total tyre force, speed]); n = 2 adds an accelerometer offset b,
  x = [m, b], h = (u0 - drag) / m - g f_roll + b (nonlinear in m);
* ``dot`` (n = 2..5): x = [m, c_1 .. c_{n-1}],
  h = (u0 - drag) / m - g f_roll + c . u[2:], a dot product of the extra
  states with regressors carried in u (what an estimator with offsets, grade
  or tyre terms looks like).

Our filters run twice: ``per-point`` (fx, hx called once per cubature point, as
FilterPy does) and ``vectorized`` (``vectorized=True``: one call on the (k, n)
array of all points). RECKF has 2^n + 1 points, the CKFs 2n. FilterPy's
``CubatureKalmanFilter`` takes ``hx(x, *hx_args)`` and ``fx(x, dt, *fx_args)``;
u goes in through ``hx_args``.

Each figure is the median over ``--blocks`` blocks of the mean step time of
``--steps / --blocks`` consecutive steps, in microseconds. The filters' blocks
are interleaved (block b of each, then block b + 1), and the ratio is the
median over blocks of ours / FilterPy's in the same block, so that the load
of a shared machine cancels. Also reported: one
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
TRUTH = np.array([1270.0, 0.05, -0.02, 0.03, 0.01])


# per point: x (n,) -> (m,)
def hx_mass1(x, u):
    return np.array([(u[0] - RHO_CDA * u[1] * u[1]) / x[0] - G_F])


def hx_mass2(x, u):
    return np.array([(u[0] - RHO_CDA * u[1] * u[1]) / x[0] - G_F + x[1]])


def hx_dot(x, u):
    return np.array([(u[0] - RHO_CDA * u[1] * u[1]) / x[0] - G_F + x[1:] @ u[2:]])


def fx(x, u):
    return x


# vectorized: X (k, n) -> (k, m)
def hx_mass1_v(X, u):
    return ((u[0] - RHO_CDA * u[1] * u[1]) / X[:, :1]) - G_F


def hx_mass2_v(X, u):
    return ((u[0] - RHO_CDA * u[1] * u[1]) / X[:, :1]) - G_F + X[:, 1:2]


def hx_dot_v(X, u):
    return ((u[0] - RHO_CDA * u[1] * u[1]) / X[:, :1]) - G_F + X[:, 1:] @ u[2:, None]


MODELS = {('mass', 1): (hx_mass1, hx_mass1_v), ('mass', 2): (hx_mass2, hx_mass2_v)}
MODELS.update({('dot', n): (hx_dot, hx_dot_v) for n in range(2, 6)})


def data(steps: int, model: str, n: int, seed: int = 1):
    """(u, z) of a drive with varying force; truth m = 1270 and TRUTH[1:n]."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * 0.01
    force = 2000.0 + 1500.0 * np.sin(0.2 * t)
    v = 5.0 + 0.0005 * np.cumsum(force) / 1270.0 * 0.01 * 100
    cols = [force, v]
    if model == 'dot':
        cols += [np.sin(0.7 * (j + 1) * t + j) for j in range(n - 1)]
    u = np.column_stack(cols)
    h = MODELS[(model, n)][0]
    z = np.array([h(TRUTH[:n], ui)[0] for ui in u]) + rng.normal(size=steps) * 0.15
    return u, z.reshape(-1, 1)


def setup(n: int):
    x0 = np.concatenate([[800.0], np.zeros(n - 1)])
    P0 = np.diag([250.0 ** 2] + [0.1 ** 2] * (n - 1))
    Q = np.diag([0.5 ** 2 * 0.01] + [1e-6 ** 2 + 1e-8] * (n - 1))
    R = np.array([[0.1 ** 2]])
    return x0, P0, Q, R


#: RECKF's bound r. One r for every state (r^-2 I): 150 suits m (kg) alone;
#: with offset states beside m it sends about 1 step in 10 to the not-PD
#: fallback (and sigma_m to 4x the CKF's), so n >= 2 is timed at r = 1e4:
#: robust term on, bracket PD (robust_not_pd is reported).
def r_bound(n: int) -> float:
    return 150.0 if n == 1 else 1.0e4


def make_ours(cls, model, n, vectorized):
    x0, P0, Q, R = setup(n)
    kw = {'rho': 1.5, 'r': r_bound(n)} if cls is RECKF else {}
    h = MODELS[(model, n)][1 if vectorized else 0]
    f = cls(fx, h, x0, P0, Q, R, vectorized=vectorized, **kw)

    def step(u, z):
        f.predict()
        f.update(z, u)
    return f, step


def make_filterpy(model, n):
    from filterpy.kalman import CubatureKalmanFilter
    x0, P0, Q, R = setup(n)
    h = MODELS[(model, n)][0]
    f = CubatureKalmanFilter(dim_x=n, dim_z=1, dt=0.01, hx=lambda x, u: h(x, u),
                             fx=lambda x, dt: x)
    f.x, f.P, f.Q, f.R = x0.copy(), P0.copy(), Q.copy(), R.copy()

    def step(u, z):
        f.predict()
        f.update(z, hx_args=(u,))
    return f, step


def time_interleaved(steppers: list, u, z, blocks: int) -> list:
    """Per stepper, the mean step time of each block, microseconds.

    The blocks are interleaved: block b of every stepper runs before block b + 1
    of any, each over the same ``steps / blocks`` samples, so that a change of
    the machine's load (2 shared cores) hits all of them alike.
    """
    per = max(1, len(u) // blocks)
    us, zs = list(u), list(z)
    out = [[] for _ in steppers]
    for b in range(blocks):
        lo = b * per
        for j, step in enumerate(steppers):
            t0 = time.perf_counter()
            for i in range(lo, lo + per):
                step(us[i], zs[i])
            out[j].append((time.perf_counter() - t0) / per * 1e6)
    return out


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


CONFIGS = [('mass', 1), ('mass', 2), ('dot', 2), ('dot', 3), ('dot', 4), ('dot', 5)]
VARIANTS = [('CKF', CKF, False), ('RECKF', RECKF, False),
            ('CKF', CKF, True), ('RECKF', RECKF, True)]


def run(steps: int = 20000, blocks: int = 40) -> dict:
    import filterpy
    rows = []
    for model, n in CONFIGS:
        u, z = data(steps, model, n)
        # agreement: our CKF (vectorized) and FilterPy's CKF, same data, same start
        f1, s1 = make_ours(CKF, model, n, True)
        f2, s2 = make_filterpy(model, n)
        diff = 0.0
        for ui, zi in zip(u[:2000], z[:2000]):
            s1(ui, zi)
            s2(ui, zi)
            m2 = float(np.ravel(f2.x)[0])
            diff = max(diff, abs(float(f1.x[0]) - m2) / abs(m2))
        fp, fp_step = make_filterpy(model, n)
        ours = [make_ours(cls, model, n, vec) for _name, cls, vec in VARIANTS]
        times = time_interleaved([fp_step] + [step for _f, step in ours], u, z, blocks)
        t_fp = statistics.median(times[0])
        rows.append({'model': model, 'n': n, 'filter': 'filterpy CKF', 'mode': 'per-point',
                     'points': 2 * n, 'us_per_step': t_fp, 'ratio_ours_to_filterpy': 1.0,
                     'final_mass': float(np.ravel(fp.x)[0]),
                     'max_rel_diff_ckf_vs_filterpy': diff})
        for (name, _cls, vec), (f, _step), t in zip(VARIANTS, ours, times[1:]):
            ratio = statistics.median(a / b for a, b in zip(t, times[0]))
            rows.append({'model': model, 'n': n, 'filter': name,
                         'mode': 'vectorized' if vec else 'per-point', 'points': len(f.points),
                         'us_per_step': statistics.median(t), 'ratio_ours_to_filterpy': ratio,
                         'final_mass': float(f.x[0]), 'robust_not_pd': f.robust_not_pd})
    est = mass_estimator_step(steps, blocks)
    return {'machine': machine(), 'filterpy': filterpy.__version__, 'steps': steps,
            'blocks': blocks, 'rows': rows, 'mass_estimator': est,
            'targets': {'1': 0.25, '2..5': 0.5}}


def table(res: dict) -> str:
    m = res['machine']
    lines = [f'core step (predict + update), median of {res["blocks"]} blocks, '
             f'{res["steps"]} steps; {m["cpu"]}, nproc {m["nproc"]}, Python {m["python"]}, '
             f'numpy {m["numpy"]}, filterpy {res["filterpy"]}, {m["date"]}, git {m["git"]}',
             'target (issue 11): vectorized ours / FilterPy <= 0.25 at n = 1, <= 0.5 at n = 2..5',
             f'{"model":<6}{"n":>2}  {"filter":<14}{"mode":<12}{"points":>6}{"us/step":>10}'
             f'{"ours/filterpy":>15}{"target":>8}{"m after run":>13}']
    for r in res['rows']:
        target = ''
        if r['filter'] != 'filterpy CKF' and r['mode'] == 'vectorized':
            lim = 0.25 if r['n'] == 1 else 0.5
            target = 'met' if r['ratio_ours_to_filterpy'] <= lim else 'MISSED'
        lines.append(f'{r["model"]:<6}{r["n"]:>2}  {r["filter"]:<14}{r["mode"]:<12}'
                     f'{r["points"]:>6}{r["us_per_step"]:>10.1f}'
                     f'{r["ratio_ours_to_filterpy"]:>15.3f}{target:>8}{r["final_mass"]:>13.2f}')
        if 'max_rel_diff_ckf_vs_filterpy' in r:
            lines.append(f'        our CKF vs FilterPy CKF, first 2000 steps: max relative '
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
