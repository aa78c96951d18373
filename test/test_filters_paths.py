"""One update path: vectorized models, per-point models and the n = 1 float branch agree.

* ``vectorized=True``: fx(X, u), hx(X, u) get all k points as one (k, n) array
  (k = 2n for CKF, 2^n + 1 for RECKF), are called once per step, and the
  filter equals the per-point run (same model) to round-off, for n = 1..5;
* a vectorized function returning a wrong shape or a non-finite value raises
  ValueError and leaves the state as it was;
* a linear model: :class:`~reckf_ros.filters.LinearKF` (the closed-form
  moments on floats, written once for every n and m) equals the cubature
  filters' point evaluation to round-off, gate and counters included (CKF:
  ``r=None``; RECKF: its r and inflation cap), and the textbook Kalman filter.
"""
import math

import numpy as np
import pytest

from reckf_ros.filters import CKF, RECKF, LinearKF

CLASSES = {'ckf': CKF, 'reckf': RECKF}


def model(n, m, seed):
    """Nonlinear f and h, per point and vectorized (the same arithmetic)."""
    rng = np.random.default_rng(seed)
    A = np.eye(n) * 0.95 + 0.05 * rng.standard_normal((n, n))
    H = rng.standard_normal((m, n))

    def fx(x, u):
        return A @ x + 0.1 * np.sin(x) + (0.0 if u is None else 0.01 * u[0])

    def hx(x, u):
        return H @ np.tanh(0.5 * x) * 2.0 + 0.05 * (H @ x) ** 2

    def fx_v(X, u):
        return X @ A.T + 0.1 * np.sin(X) + (0.0 if u is None else 0.01 * u[0])

    def hx_v(X, u):
        return np.tanh(0.5 * X) @ H.T * 2.0 + 0.05 * (X @ H.T) ** 2

    C = rng.standard_normal((n, n))
    D = rng.standard_normal((m, m))
    return dict(fx=fx, hx=hx, fx_v=fx_v, hx_v=hx_v, A=A, x0=rng.uniform(-1, 1, n),
                P0=C @ C.T / n + 0.3 * np.eye(n), Q=0.01 * np.eye(n),
                R=D @ D.T / m + 0.2 * np.eye(m),
                zs=[rng.uniform(-2, 2, m) for _ in range(40)],
                us=[rng.uniform(-1, 1, 2) for _ in range(40)])


def build(cls, mod, vectorized, **kw):
    f, h = (mod['fx_v'], mod['hx_v']) if vectorized else (mod['fx'], mod['hx'])
    return CLASSES[cls](f, h, mod['x0'], mod['P0'], mod['Q'], mod['R'],
                        vectorized=vectorized, **kw)


def run(f, mod):
    out = []
    for z, u in zip(mod['zs'], mod['us']):
        f.predict() if isinstance(f, LinearKF) else f.predict(u)
        applied = f.update(z, u)
        out.append((f.x.copy(), f.P.copy(), f.y.copy(), f.S.copy(), f.nis, applied))
    return out


def assert_same_runs(a, b, rtol):
    for k, (ra, rb) in enumerate(zip(a, b)):
        for va, vb in zip(ra[:4], rb[:4]):
            np.testing.assert_allclose(va, vb, rtol=rtol, atol=rtol * np.abs(vb).max(),
                                       err_msg=f'step {k}')
        assert ra[4] == pytest.approx(rb[4], rel=rtol, abs=rtol), k
        assert ra[5] == rb[5], k


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('m', [1, 2])
def test_vectorized_equals_per_point(cls, n, m):
    mod = model(n, m, seed=10 * n + m)
    kw = {'r': 30.0} if cls == 'reckf' else {}
    assert_same_runs(run(build(cls, mod, True, **kw), mod),
                     run(build(cls, mod, False, **kw), mod), rtol=1e-10)


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n', [1, 2, 3, 5])
def test_vectorized_functions_get_all_points_once(cls, n):
    mod = model(n, 1, seed=n)
    shapes = {'fx': [], 'hx': []}

    def fx(X, u):
        shapes['fx'].append(X.shape)
        return mod['fx_v'](X, u)

    def hx(X, u):
        shapes['hx'].append(X.shape)
        return mod['hx_v'](X, u)

    f = CLASSES[cls](fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'], vectorized=True)
    k = _points(cls, n)
    for _ in range(3):
        f.predict()
        f.update(np.zeros(1))
    assert shapes == {'fx': [(k, n)] * 3, 'hx': [(k, n)] * 3}


BAD = {'row missing': lambda Y: Y[:-1], 'flat': lambda Y: Y.ravel(),
       'transposed': lambda Y: Y.T, 'nan': lambda Y: np.where(Y == Y[1, 0], np.nan, Y),
       'inf': lambda Y: Y + np.r_[0.0, np.inf, np.zeros(Y.shape[0] - 2)][:, None]}


def _points(cls, n):
    return 2 * n if cls == 'ckf' else 2 ** n + 1


# every case but a transposed square output (CKF, n = 1, hx with m = 2: (2, 2))
BAD_CASES = [(cls, n, bad, which) for cls in CLASSES for n in (1, 2, 3) for bad in BAD
             for which in ('fx', 'hx')
             if not (bad == 'transposed' and _points(cls, n) == (n if which == 'fx' else 2))]


@pytest.mark.parametrize('cls,n,bad,which', BAD_CASES,
                         ids=['-'.join(map(str, c)).replace(' ', '_') for c in BAD_CASES])
def test_vectorized_bad_output_raises_and_leaves_state(cls, n, bad, which):
    mod = model(n, 2, seed=3 * n)
    armed = {'on': False}

    def wrap(func):
        def g(X, u):
            Y = func(X, u)
            return BAD[bad](Y) if armed['on'] else Y
        return g

    fx = wrap(mod['fx_v']) if which == 'fx' else mod['fx_v']
    hx = wrap(mod['hx_v']) if which == 'hx' else mod['hx_v']
    f = CLASSES[cls](fx, hx, mod['x0'], mod['P0'], mod['Q'], mod['R'], vectorized=True)
    f.predict()
    f.update(np.zeros(2))
    snap = (f.x.copy(), f.P.copy(), f.y.copy(), f.nis)
    armed['on'] = True
    with pytest.raises(ValueError):
        f.predict() if which == 'fx' else f.update(np.zeros(2))
    assert np.array_equal(f.x, snap[0]) and np.array_equal(f.P, snap[1])
    assert np.array_equal(f.y, snap[2]) and (f.nis == snap[3] or math.isnan(snap[3]))


FLOAT_CASES = [('ckf', {}), ('ckf', {'gate': 1.0}), ('reckf', {}), ('reckf', {'r': 5.0}),
               ('reckf', {'r': 1e-3}), ('reckf', {'r': 0.5, 'inflation_cap': 0.5}),
               ('reckf', {'r': 5.0, 'gate': 1.0})]


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n', [1, 2, 3, 5])
@pytest.mark.parametrize('vectorized', [False, True])
def test_identity_f_predict_keeps_x_exactly_and_P_symmetric(cls, n, vectorized):
    """A random-walk state: x- = x bit for bit (the mean is summed as
    x + sum w (chi* - chi)), P- = P + Q to round-off and exactly symmetric."""
    mod = model(n, 1, seed=70 + n)
    f = CLASSES[cls](lambda x, u: x, mod['hx_v'] if vectorized else mod['hx'], mod['x0'],
                     mod['P0'], mod['Q'], mod['R'], vectorized=vectorized)
    for z in mod['zs'][:10]:
        x, P = f.x.copy(), f.P.copy()
        f.predict()
        assert np.array_equal(f.x, x)
        assert np.array_equal(f.P, f.P.T)
        np.testing.assert_allclose(f.P, P + mod['Q'], rtol=1e-12, atol=1e-14)
        f.update(z)


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n,m', [(1, 2), (2, 1), (3, 2), (5, 1)])
def test_lapack_kernels_equal_numpy_linalg(cls, n, m, monkeypatch):
    """The filters call numpy's LAPACK gufuncs directly (filters._linalg._lapack_kernels);
    with the public np.linalg functions in their place the runs are the same."""
    import reckf_ros.filters._linalg as F
    mod = model(n, m, seed=90 + n + m)
    kw = {'r': 30.0} if cls == 'reckf' else {}
    fast = run(build(cls, mod, True, **kw), mod)
    for name, public in (('_EIGH', np.linalg.eigh), ('_EIGVALSH', np.linalg.eigvalsh),
                         ('_INV', np.linalg.inv), ('_SOLVE', np.linalg.solve),
                         ('_CHOLESKY', np.linalg.cholesky)):
        monkeypatch.setattr(F, name, public)
    assert_same_runs(fast, run(build(cls, mod, True, **kw), mod), rtol=1e-10)


def test_2x2_closed_forms_equal_lapack():
    """n = 2 square roots on Python floats (filters._linalg._svd_sqrt, _cholesky) and the
    linear filter's inverse against numpy.linalg over scales and condition numbers."""
    import reckf_ros.filters._linalg as F
    from reckf_ros.filters.linear import _inv
    rng = np.random.default_rng(11)
    for k in range(300):
        C = rng.standard_normal((2, 2))
        P = (C @ C.T + 10.0 ** rng.uniform(-4, 0) * np.eye(2)) * 10.0 ** rng.uniform(-8, 8)
        if k % 10 == 0:
            P[0, 1] = P[1, 0] = 0.0                       # diagonal: no rotation
        scale = np.abs(P).max()
        S = F._svd_sqrt(P)
        np.testing.assert_allclose(S @ S.T, P, rtol=1e-12, atol=1e-13 * scale)
        np.testing.assert_allclose(np.sort((S * S).sum(0)), np.linalg.eigvalsh(P),
                                   rtol=1e-9, atol=1e-13 * scale)   # columns: sqrt(lambda) u
        np.testing.assert_allclose(F._cholesky(P), np.linalg.cholesky(P), rtol=1e-12,
                                   atol=1e-13 * np.sqrt(scale))
        inv = np.linalg.inv(P)
        np.testing.assert_allclose(_inv(P.tolist()), inv, rtol=1e-8,
                                   atol=1e-12 * np.abs(inv).max())
        sym = P + np.array([[0.0, 1e-3], [-1e-3, 0.0]]) * scale
        np.testing.assert_array_equal(F._symmetric(sym), 0.5 * (sym + sym.T))
    assert F._cholesky(np.array([[1.0, 2.0], [2.0, 1.0]])) is None
    assert F._cholesky(np.array([[-1.0, 0.0], [0.0, 1.0]])) is None


def test_set_noise_checks_unless_told_not_to():
    """set_noise(Q=, R=) validates as the setters do; check=False takes the arrays as
    given (the estimators' diagonal noises, built positive)."""
    mod = model(2, 1, seed=130)
    f = build('reckf', mod, True)
    with pytest.raises(ValueError):
        f.set_noise(R=np.array([[-1.0]]))
    with pytest.raises(ValueError):
        f.set_noise(Q=np.array([[1.0, 2.0], [0.0, 1.0]]))
    R = np.array([[0.5]])
    f.set_noise(R=R, check=False)
    assert f.R is R
    Q = np.diag([1e-4, 2e-4])
    f.set_noise(Q=Q)
    np.testing.assert_array_equal(f.Q, Q)


def linear_model(n, m, seed):
    """h(x, u) = H(u) x + c(u), as points (vectorized) and as ``hx_linear``."""
    rng = np.random.default_rng(seed)
    H0, H1 = rng.standard_normal((m, n)), rng.standard_normal((m, n))
    c0 = rng.standard_normal(m)

    def H(u):
        return H0 + (0.0 if u is None else u[0]) * H1

    def c(u):
        return c0 * (1.0 if u is None else 1.0 + u[1])

    mod = model(n, m, seed)
    A = mod['A']
    mod['fx_v'] = lambda X, u: X @ A.T                    # linear f too: x- = A x
    mod['hx_v'] = lambda X, u: X @ H(u).T + c(u)
    mod['hx_linear'] = lambda u: (H(u), c(u))
    return mod


def linear_filter(cls, mod, kw):
    """The linear filter that computes what ``cls`` does on the linear model."""
    r = None if cls == 'ckf' else kw.get('r', math.inf)
    return LinearKF(mod['x0'], mod['P0'], mod['Q'], mod['R'], F=mod['A'], h=mod['hx_linear'],
                    r=r, gate=kw.get('gate'), inflation_cap=kw.get('inflation_cap'))


LINEAR_CASES = [('ckf', {}), ('ckf', {'gate': 1.0}), ('reckf', {}), ('reckf', {'r': 5.0}),
                ('reckf', {'r': 1e-3}), ('reckf', {'r': 0.5, 'inflation_cap': 0.5}),
                ('reckf', {'r': 5.0, 'gate': 1.0})]


@pytest.mark.parametrize('cls,kw', LINEAR_CASES,
                         ids=[f'{c}-' + '-'.join(f'{k}{v:g}' for k, v in kw.items())
                              for c, kw in LINEAR_CASES])
@pytest.mark.parametrize('n', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('m', [1, 2])
def test_linear_measurement_closed_form_equals_the_points(cls, kw, n, m):
    """LinearKF: zhat, P_zz, P_xz in closed form equal the cubature sums for a
    linear f and h (the rules are exact to degree 3: round-off only), so x, P, y, S,
    NIS, gate decisions and RECKF's Eq. (27) counters equal the point evaluation's,
    n = 1..5, m = 1..2, 40 steps with inputs that change H and c."""
    mod = linear_model(n, m, seed=70 + 10 * n + m)
    points = CLASSES[cls](mod['fx_v'], mod['hx_v'], mod['x0'], mod['P0'], mod['Q'], mod['R'],
                          vectorized=True, **kw)
    closed = linear_filter(cls, mod, kw)
    a, b = run(closed, mod), run(points, mod)
    # 1e-12 of the largest entry; with r = 5 (no cap) Eq. (27)'s bracket nears
    # singular and P grows ~100x over the 40 steps, amplifying either path's
    # round-off to ~6e-11 (the r = 5 rows only)
    assert_same_runs(a, b, rtol=1e-10 if kw.get('r') == 5.0 else 1e-12)
    counters = [(f.innovation_rejections, f.robust_capped, f.robust_not_pd)
                for f in (closed, points)]
    assert counters[0] == counters[1]
    if 'gate' in kw:
        assert 0 < counters[0][0] < len(mod['zs'])       # the gate acted, and not always
    if kw.get('r') == 1e-3:
        assert counters[0][2] == len(mod['zs'])          # Eq. (27) bracket not PD each time


@pytest.mark.parametrize('bad', ['shape', 'nan', 'inf'])
def test_linear_measurement_bad_H_raises_and_leaves_state(bad):
    mod = linear_model(2, 1, seed=5)
    H = {'shape': np.ones((2, 2)), 'nan': np.array([[np.nan, 1.0]]),
         'inf': np.array([[np.inf, 1.0]])}[bad]
    f = LinearKF(mod['x0'], mod['P0'], mod['Q'], mod['R'], h=lambda u: (H, 0.0), r=5.0)
    snap = (f.x.copy(), f.P.copy())
    with pytest.raises(ValueError):
        f.update(np.zeros(1))
    assert np.array_equal(f.x, snap[0]) and np.array_equal(f.P, snap[1])


def textbook_kf(mod, steps, r=None):
    """The Kalman filter as printed (x- = A x, P- = A P A^T + Q; K = P H^T S^-1,
    P = P - K S K^T), or with r the information form (P^-1 + H^T R^-1 H)^-1."""
    x, P, out = mod['x0'].copy(), mod['P0'].copy(), []
    for z, u in zip(mod['zs'][:steps], mod['us'][:steps]):
        x, P = mod['A'] @ x, mod['A'] @ P @ mod['A'].T + mod['Q']
        H, c = mod['hx_linear'](u)
        S = H @ P @ H.T + mod['R']
        K = P @ H.T @ np.linalg.inv(S)
        y = z - (H @ x + c)
        x = x + K @ y
        if r is None:
            P = P - K @ S @ K.T
        else:
            P = np.linalg.inv(np.linalg.inv(P) + H.T @ np.linalg.inv(mod['R']) @ H)
        out.append((x.copy(), P.copy(), y, S, float(y @ np.linalg.solve(S, y)), True))
    return out


@pytest.mark.parametrize('r', [None, math.inf])
@pytest.mark.parametrize('n,m', [(1, 1), (2, 1), (1, 2), (2, 2), (3, 2), (4, 1)])
def test_linear_filter_equals_the_textbook_kalman_filter(r, n, m):
    """LinearKF (one update for every n and m; 1x1 and 2x2 written out on floats)
    equals the printed Kalman filter, in covariance form (r None, the CKF's
    posterior) and in information form (r = inf, the RECKF's without its term)."""
    mod = linear_model(n, m, seed=300 + 10 * n + m)
    f = LinearKF(mod['x0'], mod['P0'], mod['Q'], mod['R'], F=mod['A'], h=mod['hx_linear'], r=r)
    assert_same_runs(run(f, mod), textbook_kf(mod, 40, r), rtol=1e-9)
    assert (f.innovation_rejections, f.robust_capped, f.robust_not_pd) == (0, 0, 0)


@pytest.mark.parametrize('n,m', [(2, 1), (1, 2), (2, 2)])
def test_linear_filter_robust_term_and_cap_as_reckf(n, m):
    """The robust term and its inflation cap: LinearKF's counters and numbers as
    RECKF's on the same linear model (the cap acts at every step for m < n)."""
    mod = linear_model(n, m, seed=400 + 10 * n + m)
    kw = {'r': 0.5, 'inflation_cap': 0.5}
    f = linear_filter('reckf', mod, kw)
    g = CLASSES['reckf'](mod['fx_v'], mod['hx_v'], mod['x0'], mod['P0'], mod['Q'], mod['R'],
                         vectorized=True, **kw)
    assert_same_runs(run(f, mod), run(g, mod), rtol=1e-10)
    assert f.robust_capped == g.robust_capped > 0
    if m < n:
        assert f.robust_capped == len(mod['zs'])
