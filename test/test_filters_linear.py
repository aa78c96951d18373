"""CKF and RECKF(r = inf) on linear-Gaussian models equal the textbook Kalman filter.

Both cubature rules are exact to degree 3, so on x+ = A x + B u + w,
z = H x + D u + v the cubature filters must reproduce the Kalman filter
(predict: A P A^T + Q; update: S = H P H^T + R, K = P H^T S^-1,
x += K (z - H x), P -= K S K^T) to round-off, for any square root of P and
any rho.  RECKF's covariance is Eq. (27) with r = inf, i.e. the information
form inv(inv(Pp) + H^T R^-1 H), which equals the Kalman P.

The Kalman filter below is written from the textbook, independently of
reckf_ros.filters.
"""
import itertools
import math

import numpy as np
import pytest

from reckf_ros.filters import CKF, RECKF

RTOL = 1e-9
N_STEPS = 300


class TextbookKF:
    def __init__(self, A, B, H, D, x0, P0, Q, R):
        self.A, self.B, self.H, self.D = A, B, H, D
        self.x, self.P, self.Q, self.R = x0.copy(), P0.copy(), Q.copy(), R.copy()

    def predict(self, u):
        self.x = self.A @ self.x + self.B @ u
        self.P = self.A @ self.P @ self.A.T + self.Q

    def update(self, z, u):
        H = self.H
        S = H @ self.P @ H.T + self.R
        K = np.linalg.solve(S, H @ self.P).T          # P H^T S^-1 (S, P symmetric)
        self.x = self.x + K @ (z - H @ self.x - self.D @ u)
        self.P = self.P - K @ S @ K.T
        self.P = 0.5 * (self.P + self.P.T)


def _spd(rng, n, lo=0.05, hi=5.0):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = (q * rng.uniform(lo, hi, n)) @ q.T
    return 0.5 * (M + M.T)                            # exactly symmetric


def make_model(n, m, seed, nu=2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= rng.uniform(0.7, 1.02) / max(abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((n, nu))
    H = rng.standard_normal((m, n))
    D = rng.standard_normal((m, nu)) * 0.3
    Q = _spd(rng, n, 0.01, 1.0)
    R = _spd(rng, m, 0.05, 2.0)
    P0 = _spd(rng, n, 0.5, 20.0)
    x0 = rng.uniform(-5, 5, n)
    return rng, dict(A=A, B=B, H=H, D=D, Q=Q, R=R, P0=P0, x0=x0)


def model_functions(mod, calls=None):
    A, B, H, D = mod['A'], mod['B'], mod['H'], mod['D']
    n, m = A.shape[0], H.shape[0]

    def fx(x, u):
        assert np.shape(x) == (n,)
        if calls is not None:
            calls['fx'] += 1
        return A @ x + B @ np.asarray(u, dtype=float)

    def hx(x, u):
        assert np.shape(x) == (n,)
        if calls is not None:
            calls['hx'] += 1
        return H @ x + D @ np.asarray(u, dtype=float)

    return fx, hx


def assert_close_state(f, ref, where):
    x, P = np.asarray(f.x, dtype=float), np.asarray(f.P, dtype=float)
    assert x.shape == ref.x.shape, where
    assert P.shape == ref.P.shape, where
    xs = max(1.0, np.linalg.norm(ref.x))
    Ps = np.linalg.norm(ref.P)
    ex = np.linalg.norm(x - ref.x) / xs
    eP = np.linalg.norm(P - ref.P) / Ps
    assert ex <= RTOL and eP <= RTOL, f'{where}: rel. dev x {ex:.3e}, P {eP:.3e}'


def _filters(fx, hx, mod):
    args = (fx, hx, mod['x0'].copy(), mod['P0'].copy(), mod['Q'].copy(), mod['R'].copy())
    yield 'ckf', CKF(*args)
    for rho in (0.5, 1.0, 1.5, 3.0):
        yield f'reckf-rho{rho}', RECKF(*args, rho=rho, r=math.inf)
    yield 'reckf-default', RECKF(*args)


NM = list(itertools.product((1, 2, 3), (1, 2, 3)))
#: the three-state cases (1-3 s each) run in the full tier only
NM_CASES = [pytest.param(n, m, id=f'n{n}m{m}', marks=[pytest.mark.slow] if n == 3 else [])
            for n, m in NM]


@pytest.mark.parametrize('n,m', NM_CASES)
def test_equals_textbook_kalman_300_random_steps(n, m):
    _, mod = make_model(n, m, seed=100 * n + m)
    fx, hx = model_functions(mod)
    for name, f in _filters(fx, hx, mod):
        rng = np.random.default_rng(7 + 10 * n + m)       # same sequence for every filter
        ref = TextbookKF(mod['A'], mod['B'], mod['H'], mod['D'], mod['x0'], mod['P0'],
                         mod['Q'], mod['R'])
        xt = mod['x0'] + rng.standard_normal(n)
        Lq, Lr = np.linalg.cholesky(mod['Q']), np.linalg.cholesky(mod['R'])
        for k in range(N_STEPS):
            u = rng.uniform(-1, 1, 2)
            op = rng.random()
            if op < 0.6:                 # predict + update (the usual cycle)
                xt = mod['A'] @ xt + mod['B'] @ u + Lq @ rng.standard_normal(n)
                z = mod['H'] @ xt + mod['D'] @ u + Lr @ rng.standard_normal(m)
                f.predict(u); ref.predict(u)
                f.update(z, u); ref.update(z, u)
            elif op < 0.8:               # predict only (a step without measurement)
                xt = mod['A'] @ xt + mod['B'] @ u + Lq @ rng.standard_normal(n)
                f.predict(u); ref.predict(u)
            else:                        # a second measurement at the same time
                z = mod['H'] @ xt + mod['D'] @ u + Lr @ rng.standard_normal(m)
                f.update(z, u); ref.update(z, u)
            assert_close_state(f, ref, f'{name} n={n} m={m} step {k}')
            # keep the true state bounded for mildly unstable A
            if np.linalg.norm(xt) > 1e3:
                xt *= 1e3 / np.linalg.norm(xt)


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
def test_one_step_against_closed_form(cls):
    """One predict + update, against the closed forms written out by hand."""
    rng, mod = make_model(2, 2, seed=42)
    fx, hx = model_functions(mod)
    args = (fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'])
    f = CKF(*args) if cls == 'ckf' else RECKF(*args, rho=1.5, r=math.inf)
    u = np.array([0.3, -0.2])
    z = np.array([1.0, -2.0])
    A, B, H, D = mod['A'], mod['B'], mod['H'], mod['D']
    xp = A @ mod['x0'] + B @ u
    Pp = A @ mod['P0'] @ A.T + mod['Q']
    f.predict(u)
    np.testing.assert_allclose(f.x, xp, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f.P, Pp, rtol=1e-11, atol=1e-12 * np.linalg.norm(Pp))
    Pinfo = np.linalg.inv(np.linalg.inv(Pp) + H.T @ np.linalg.inv(mod['R']) @ H)
    xpost = xp + Pinfo @ H.T @ np.linalg.inv(mod['R']) @ (z - H @ xp - D @ u)
    f.update(z, u)
    np.testing.assert_allclose(f.x, xpost, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(f.P, Pinfo, rtol=1e-10, atol=1e-11 * np.linalg.norm(Pinfo))


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
def test_state_and_noise_matrices_are_read_write(cls):
    """Writing f.x, f.P, f.Q, f.R takes effect in the next step."""
    rng, mod = make_model(2, 1, seed=5)
    fx, hx = model_functions(mod)
    args = (fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'])
    f = CKF(*args) if cls == 'ckf' else RECKF(*args)
    ref = TextbookKF(mod['A'], mod['B'], mod['H'], mod['D'], mod['x0'], mod['P0'],
                     mod['Q'], mod['R'])
    u = np.array([0.1, 0.2])
    for k in range(20):
        if k == 5:
            newx = np.array([3.0, -1.0])
            newP = _spd(rng, 2, 0.5, 4.0)
            f.x = newx.copy(); ref.x = newx.copy()
            f.P = newP.copy(); ref.P = newP.copy()
        if k == 10:
            newQ = _spd(rng, 2, 0.5, 2.0)
            f.Q = newQ.copy(); ref.Q = newQ.copy()
        if k == 15:
            newR = np.array([[7.5]])
            f.R = newR.copy(); ref.R = newR.copy()
        f.predict(u); ref.predict(u)
        z = np.array([rng.standard_normal()])
        f.update(z, u); ref.update(z, u)
        assert_close_state(f, ref, f'{cls} step {k}')
    for attr in ('x', 'P', 'Q', 'R'):
        assert isinstance(getattr(f, attr), np.ndarray), attr
    np.testing.assert_array_equal(f.Q, ref.Q)
    np.testing.assert_array_equal(f.R, ref.R)


@pytest.mark.parametrize('cls,n', [('ckf', 1), ('ckf', 3), ('reckf', 1), ('reckf', 3)])
def test_fx_hx_called_once_per_point_with_1d_states(cls, n):
    """fx/hx get (n,) arrays, one call per cubature point (2n CKF, 2^n + 1 RECKF)."""
    rng, mod = make_model(n, 2, seed=11)
    calls = {'fx': 0, 'hx': 0}
    fx, hx = model_functions(mod, calls)
    args = (fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'])
    f = CKF(*args) if cls == 'ckf' else RECKF(*args, rho=1.5)
    npts = 2 * n if cls == 'ckf' else 2 ** n + 1
    u = np.zeros(2)
    f.predict(u)
    assert calls == {'fx': npts, 'hx': 0}, calls
    f.update(np.zeros(2), u)
    assert calls == {'fx': npts, 'hx': npts}, calls


def test_u_is_passed_through_and_defaults_to_none():
    seen = []

    def fx(x, u):
        seen.append(('f', None if u is None else np.asarray(u, dtype=float).tolist()))
        return x

    def hx(x, u):
        seen.append(('h', None if u is None else np.asarray(u, dtype=float).tolist()))
        return x[:1]

    for cls in (CKF, RECKF):
        seen.clear()
        f = cls(fx, hx, np.zeros(2), np.eye(2), np.eye(2) * 0.1, np.eye(1))
        f.predict()
        f.update(np.array([0.5]))
        f.predict([1.0, 2.0])
        f.update(np.array([0.5]), [3.0])
        kinds = {(k, None if v is None else tuple(v)) for k, v in seen}
        assert kinds == {('f', None), ('h', None), ('f', (1.0, 2.0)), ('h', (3.0,))}, kinds


@pytest.mark.parametrize('n,m', [(1, 1), (2, 2), (3, 1)])
def test_injected_point_rules(n, m):
    """points= takes a rule object: the default rules injected explicitly give the
    same run; any degree-3 rule (here the embedded one in the CKF) still equals
    the Kalman filter on a linear model; a rule of the wrong dimension is refused."""
    from reckf_ros.filters import EmbeddedRule, SphericalRadialRule
    _, mod = make_model(n, m, seed=900 + 10 * n + m)
    fx, hx = model_functions(mod)
    args = (fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'])
    pairs = [(CKF(*args), CKF(*args, points=SphericalRadialRule(n))),
             (RECKF(*args, rho=3.0), RECKF(*args, points=EmbeddedRule(n, 3.0)))]
    ckf_emb = CKF(*args, points=EmbeddedRule(n, 1.5))
    ref = TextbookKF(mod['A'], mod['B'], mod['H'], mod['D'], mod['x0'], mod['P0'],
                     mod['Q'], mod['R'])
    rng = np.random.default_rng(3)
    for k in range(30):
        u = rng.uniform(-1, 1, 2)
        z = rng.standard_normal(m)
        for f in [g for pair in pairs for g in pair] + [ckf_emb]:
            f.predict(u)
            f.update(z, u)
        ref.predict(u)
        ref.update(z, u)
        for a, b in pairs:
            np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(a.P, b.P, rtol=1e-12, atol=1e-14)
        assert_close_state(ckf_emb, ref, f'CKF with embedded points, step {k}')
    for C in (CKF, RECKF):
        with pytest.raises(ValueError):
            C(*args, points=SphericalRadialRule(n + 1))
