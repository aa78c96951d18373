"""The robust covariance update of RECKF, Eq. (27), on linear models.

For a linear model Pxz = Pp H^T, so Eq. (27) reads
    P = inv(inv(Pp) + H^T R^-1 H - r^-2 I).
Fallback (filters.RECKF docstring): when the bracket is not positive
definite, the step takes the r = inf posterior inv(inv(Pp) + H^T R^-1 H),
robust_not_pd is incremented and P stays symmetric positive definite
(P <= Pp). The optional inflation cap c replaces r^-2 by
min(r^-2, c lambda_min(H^T R^-1 H)).
The state update uses K = Pxz Pzz^-1 and so does not depend on r in one step.

All expectations are computed here with plain numpy (independent of
reckf_ros.filters).
"""
import math

import numpy as np
import pytest

from reckf_ros.filters import RECKF


def _spd(rng, n, lo, hi):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = (q * rng.uniform(lo, hi, n)) @ q.T
    return 0.5 * (M + M.T)


def make(n, m, seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    H = rng.standard_normal((m, n))
    return rng, dict(A=A, H=H, Q=_spd(rng, n, 0.05, 1.0), R=_spd(rng, m, 0.1, 2.0),
                     P0=_spd(rng, n, 0.5, 10.0), x0=rng.uniform(-3, 3, n))


def funcs(mod):
    A, H = mod['A'], mod['H']
    return (lambda x, u: A @ x), (lambda x, u: H @ x)


def new_filter(mod, r, rho=1.5):
    fx, hx = funcs(mod)
    return RECKF(fx, hx, mod['x0'].copy(), mod['P0'].copy(), mod['Q'].copy(), mod['R'].copy(),
                 rho=rho, r=r)


def info_matrix(Pp, H, R):
    return np.linalg.inv(Pp) + H.T @ np.linalg.solve(R, H)


def is_pd(M):
    return np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b)


CASES = [(1, 1), (2, 1), (2, 2), (3, 1), (3, 2), (1, 2)]
CASE_IDS = [f'n{n}m{m}' for n, m in CASES]


@pytest.mark.parametrize('frac', [0.1, 0.4, 0.8, 0.95])
@pytest.mark.parametrize('n,m', CASES, ids=CASE_IDS)
def test_one_step_equals_eq27_closed_form(n, m, frac):
    """P = inv(inv(Pp) + H^T R^-1 H - r^-2 I) to 1e-10 with r^-2 = frac * lambda_min."""
    rng, mod = make(n, m, seed=31 * n + m)
    A, H, R = mod['A'], mod['H'], mod['R']
    Pp = A @ mod['P0'] @ A.T + mod['Q']
    M = info_matrix(Pp, H, R)
    lam = np.linalg.eigvalsh(M).min()
    r = 1.0 / math.sqrt(frac * lam)
    f = new_filter(mod, r)
    f.predict()
    np.testing.assert_allclose(f.P, Pp, rtol=1e-11, atol=1e-12 * np.linalg.norm(Pp))
    z = rng.standard_normal(m)
    xp = A @ mod['x0']
    f.update(z)
    P_exp = np.linalg.inv(M - r ** -2 * np.eye(n))
    assert rel(f.P, P_exp) <= 1e-10, rel(f.P, P_exp)
    K = Pp @ H.T @ np.linalg.inv(H @ Pp @ H.T + R)
    x_exp = xp + K @ (z - H @ xp)
    assert np.linalg.norm(f.x - x_exp) <= 1e-10 * max(1.0, np.linalg.norm(x_exp))
    assert f.robust_not_pd == 0


@pytest.mark.parametrize('n,m', CASES, ids=CASE_IDS)
def test_robust_P_exceeds_kalman_P_and_is_monotone_in_r(n, m):
    rng, mod = make(n, m, seed=500 + 7 * n + m)
    A, H, R = mod['A'], mod['H'], mod['R']
    Pp = A @ mod['P0'] @ A.T + mod['Q']
    lam = np.linalg.eigvalsh(info_matrix(Pp, H, R)).min()
    r_min = 1.0 / math.sqrt(0.9 * lam)               # the bracket stays PD for r >= r_min
    rs = [r_min * s for s in (1.0, 1.5, 3.0, 10.0, 100.0, 1e4, 1e6)] + [math.inf]
    z = rng.standard_normal(m)
    Ps, xs = [], []
    for r in rs:
        f = new_filter(mod, r)
        f.predict()
        f.update(z)
        assert f.robust_not_pd == 0
        Ps.append(np.array(f.P, dtype=float))
        xs.append(np.array(f.x, dtype=float))
    P_inf = Ps[-1]
    scale = np.linalg.norm(P_inf)
    # finite r: P - P_inf is PSD and, for moderate r, clearly nonzero
    for r, P in zip(rs[:-1], Ps[:-1]):
        ev = np.linalg.eigvalsh(0.5 * ((P - P_inf) + (P - P_inf).T))
        assert ev.min() >= -1e-11 * scale, (r, ev)
    for P in Ps[:3]:
        assert np.linalg.norm(P - P_inf) > 1e-3 * scale
    # monotone: P(r1) >= P(r2) for r1 < r2 (Loewner order)
    for P1, P2 in zip(Ps[:-1], Ps[1:]):
        ev = np.linalg.eigvalsh(0.5 * ((P1 - P2) + (P1 - P2).T))
        assert ev.min() >= -1e-11 * scale, ev
    # and the distance to P_inf shrinks to 0 as r grows (~ r^-2)
    d = [np.linalg.norm(P - P_inf) for P in Ps[:-1]]
    assert all(a >= b for a, b in zip(d[:-1], d[1:])), d
    assert d[-1] <= 1e-9 * scale, d
    # the state after one step does not depend on r (K = Pxz Pzz^-1)
    for x in xs:
        assert np.linalg.norm(x - xs[-1]) <= 1e-10 * max(1.0, np.linalg.norm(xs[-1]))


@pytest.mark.parametrize('n,m', CASES, ids=CASE_IDS)
def test_bracket_just_not_pd_falls_back(n, m):
    rng, mod = make(n, m, seed=41 * n + m)
    A, H, R = mod['A'], mod['H'], mod['R']
    Pp = A @ mod['P0'] @ A.T + mod['Q']
    M = info_matrix(Pp, H, R)
    r = 1.0 / math.sqrt(1.05 * np.linalg.eigvalsh(M).min())
    f = new_filter(mod, r)
    f.predict()
    f.update(rng.standard_normal(m))
    assert f.robust_not_pd == 1
    assert rel(f.P, np.linalg.inv(M)) <= 1e-10


@pytest.mark.parametrize('cap', [0.25, 0.5, 1.0])
@pytest.mark.parametrize('m', [1, 2])
def test_inflation_cap_limits_theta_to_the_measured_information(cap, m):
    """n = 1: theta = min(r^-2, cap * H^T R^-1 H); P never exceeds the prior."""
    rng, mod = make(1, m, seed=300 + m)
    A, H, R = mod['A'], mod['H'], mod['R']
    for r in (1e-3, 0.3, 3.0, 1e3):
        f = RECKF(*funcs(mod), mod["x0"], mod["P0"], mod["Q"], R, r=r,
                  inflation_cap=cap)
        for _ in range(20):
            f.predict()
            Pp = float(f.P[0, 0])
            f.update(rng.standard_normal(m))
            measured = (H.T @ np.linalg.solve(R, H)).item()
            theta = min(r ** -2, cap * measured)
            expected = 1.0 / (1.0 / Pp + measured - theta)
            assert float(f.P[0, 0]) == pytest.approx(expected, rel=1e-10)
            assert float(f.P[0, 0]) <= Pp * (1 + 1e-12)


def test_inflation_cap_keeps_weak_measurements_from_pumping_P():
    """A barely informative sensor: uncapped Eq. (27) holds P near r^2, capped it shrinks."""
    mod = {'x0': np.zeros(1), 'P0': np.eye(1) * 1e-2, 'Q': np.zeros((1, 1))}
    fx, hx = (lambda x, u: x), (lambda x, u: 1e-3 * x)
    rng = np.random.default_rng(9)
    raw = RECKF(fx, hx, mod['x0'], mod['P0'], mod['Q'], np.eye(1), r=1.0)
    capped = RECKF(fx, hx, mod['x0'], mod['P0'], mod['Q'], np.eye(1), r=1.0, inflation_cap=0.5)
    for _ in range(200):
        z = rng.standard_normal(1)
        for f in (raw, capped):
            f.predict()
            f.update(z)
    assert float(raw.P[0, 0]) > 0.1          # pumped from 1e-2 to the order of r^2 = 1
    assert float(capped.P[0, 0]) <= 1e-2     # never above where it started
    assert capped.robust_capped == 200 and capped.robust_not_pd == 0


def test_inflation_cap_is_validated():
    mod = {'x0': np.zeros(1), 'P0': np.eye(1), 'Q': np.zeros((1, 1))}
    for bad in (0.0, -0.1, 1.5, math.nan, 'x'):
        with pytest.raises(ValueError):
            RECKF(lambda x, u: x, lambda x, u: x, mod['x0'], mod['P0'], mod['Q'], np.eye(1),
                  r=1.0, inflation_cap=bad)


@pytest.mark.parametrize('r', [1e-3, 1e-1])
@pytest.mark.parametrize('n,m', CASES, ids=CASE_IDS)
def test_small_r_triggers_fallback(n, m, r):
    rng, mod = make(n, m, seed=900 + 3 * n + m)
    A, H, R = mod['A'], mod['H'], mod['R']
    f = new_filter(mod, r)
    assert f.robust_not_pd == 0
    Pp = A @ mod['P0'] @ A.T + mod['Q']
    M = info_matrix(Pp, H, R)
    assert r ** -2 > 0.5 * np.linalg.eigvalsh(M).min(), 'test set-up: r must be small enough'
    f.predict()
    assert f.robust_not_pd == 0, 'predict must not count fallbacks'
    f.update(rng.standard_normal(m))
    assert f.robust_not_pd == 1
    P = np.array(f.P, dtype=float)
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(f.x))
    assert np.linalg.norm(P - P.T) <= 1e-12 * np.linalg.norm(P)
    assert is_pd(P)
    P_exp = np.linalg.inv(M)
    assert rel(P, P_exp) <= 1e-10, rel(P, P_exp)
    assert np.linalg.eigvalsh(Pp - P).min() >= -1e-10 * np.linalg.norm(P)


# A bracket within a fraction MIN_MARGIN of singular amplifies roundoff by
# about 1/MIN_MARGIN in P and, through the gain, in x: keep the compared runs
# away from near-ties so that 1e-9 measures the implementation, not the
# conditioning of the case.
MIN_MARGIN = 5e-2


def linear_robust_reference(mod, r, zs):
    """Multi-step linear RECKF: KF mean, Eq. (27) covariance, spec'd fallback.

    Returns [(x, P, fallbacks so far)] and the smallest relative margin
    |lambda_min(M) - r^-2| / lambda_min(M) of the PD decision over the run.
    """
    A, H, Q, R = mod['A'], mod['H'], mod['Q'], mod['R']
    n = A.shape[0]
    x, P = mod['x0'].copy(), mod['P0'].copy()
    fallbacks, out, margin = 0, [], math.inf
    r2 = 0.0 if math.isinf(r) else r ** -2
    for z in zs:
        x = A @ x
        P = A @ P @ A.T + Q
        S = H @ P @ H.T + R
        x = x + P @ H.T @ np.linalg.solve(S, z - H @ x)
        M = info_matrix(P, H, R)
        lam = np.linalg.eigvalsh(0.5 * (M + M.T)).min()
        margin = min(margin, abs(lam - r2) / lam)
        if lam - r2 > 0:
            B = M - r2 * np.eye(n)
        else:
            B = M
            fallbacks += 1
        P = np.linalg.inv(B)
        P = 0.5 * (P + P.T)
        out.append((x.copy(), P.copy(), fallbacks))
    return out, margin


@pytest.mark.parametrize('n,m', CASES, ids=CASE_IDS)
def test_multistep_with_fallback_bookkeeping(n, m):
    """100 steps, many r: x, P and the fallback count equal the reference at every step."""
    rng, mod = make(n, m, seed=1234 + n * 10 + m)
    zs = [rng.standard_normal(m) * 2 for _ in range(100)]
    A, H, R = mod['A'], mod['H'], mod['R']
    ref_inf, _ = linear_robust_reference(mod, math.inf, zs)
    lam_ss = np.linalg.eigvalsh(info_matrix(A @ ref_inf[-1][1] @ A.T + mod['Q'], H, R)).min()
    # the r values: a scan of r^-2 = c * lambda_ss plus fixed ones, keeping the
    # runs whose every decision has a clear margin (no near-ties); both kinds
    # must be among them: runs that use the robust term throughout and runs
    # that fall back.
    candidates = [1.0 / math.sqrt(c * lam_ss) for c in np.geomspace(0.05, 3.0, 15)]
    candidates += [0.05, 1e3]
    runs = [(r, *linear_robust_reference(mod, r, zs)) for r in candidates]
    runs = [(r, ref) for r, ref, margin in runs if margin > MIN_MARGIN]
    assert any(ref[-1][2] == 0 and not math.isinf(r) for r, ref in runs), 'no robust-only run'
    assert any(ref[-1][2] > 0 for r, ref in runs), 'no run with fallbacks'
    for r, ref in runs:
        f = new_filter(mod, r)
        for k, z in enumerate(zs):
            f.predict()
            f.update(z)
            x_e, P_e, fb = ref[k]
            assert f.robust_not_pd == fb, (r, k, f.robust_not_pd, fb)
            assert rel(f.P, P_e) <= 1e-9, (r, k, rel(f.P, P_e))
            assert np.linalg.norm(f.x - x_e) <= 1e-9 * max(1.0, np.linalg.norm(x_e)), (r, k)


def test_r_inf_never_falls_back():
    rng, mod = make(3, 2, seed=77)
    f = new_filter(mod, math.inf)
    for _ in range(50):
        f.predict()
        f.update(rng.standard_normal(2) * 100)
    assert f.robust_not_pd == 0
