"""Property tests of the filter core (hypothesis, derandomised) and its input contract.

* random finite problems (linear and mildly nonlinear, n, m <= 3, SPD P0,
  Q = PSD (any rank) + a small floor, SPD R, r in [1e-2, inf], several rho)
  => after every predict/update x and P are finite, P is symmetric
  (1e-9 relative) and positive definite;
* bad inputs (NaN/inf in z or u, wrong shapes, bad fx/hx output), both from
  hypothesis and on fixed problems covering n = 1 (a separate code path) =>
  ValueError, and x, P, Q, R and the counters exactly as before; the filter
  then continues exactly as a twin that never saw the bad call;
* bad constructor arguments (non-finite, wrong shape, non-symmetric P0/Q/R,
  P0 not PD, Q/R not PSD) => ValueError;
* the core imports no ROS module (and reckf_ros.filters only numpy + stdlib).
"""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reckf_ros.filters import CKF, RECKF

REPO = Path(__file__).resolve().parents[1]

SETTINGS = settings(deadline=None, max_examples=100, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
# the bad-input properties run ~20 bad calls (each on a fresh filter and its twin) per example
SETTINGS_BAD = settings(SETTINGS, max_examples=50)


# ==========================================================================
# random problems
# ==========================================================================

def _spd(rng, n, scale, eps):
    A = rng.standard_normal((n, n))
    M = scale * (A @ A.T / n + eps * np.eye(n))
    return 0.5 * (M + M.T)


def _psd(rng, n, scale, rank):
    C = rng.standard_normal((n, rank))
    M = scale * (C @ C.T)
    return 0.5 * (M + M.T)


@st.composite
def problems(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    kind = draw(st.sampled_from(['linear', 'nonlinear']))
    algo = draw(st.sampled_from(['ckf', 'reckf']))
    rho = draw(st.sampled_from([0.5, 1.0, 1.5, 3.0]) | st.floats(0.5, 5.0))
    r = draw(st.just(math.inf) | st.floats(1e-2, 1e6))
    p_scale = draw(st.floats(1e-3, 1e2))
    p_eps = draw(st.floats(1e-3, 1.0))
    q_scale = draw(st.floats(1e-6, 1.0))
    q_rank = draw(st.integers(0, n))
    r_scale = draw(st.floats(1e-3, 10.0))
    ops = draw(st.lists(st.sampled_from(['p', 'u', 'pu']), min_size=1, max_size=12))
    use_u = draw(st.booleans())

    rng = np.random.default_rng(seed)
    # singular values of A in [0.5, 1.05]: the model never collapses P numerically
    U, _s, Vt = np.linalg.svd(rng.standard_normal((n, n)))
    A = (U * rng.uniform(0.5, 1.05, n)) @ Vt
    B = rng.standard_normal((n, 2)) * 0.5
    H = rng.standard_normal((m, n))
    x0 = rng.uniform(-10, 10, n)
    P0 = _spd(rng, n, p_scale, p_eps)
    Q = _psd(rng, n, q_scale, q_rank) + q_scale * 1e-3 * np.eye(n)
    R = _spd(rng, m, r_scale, 0.05)
    zs = [rng.uniform(-20, 20, m) for _ in ops]
    us = [rng.uniform(-2, 2, 2) if use_u else None for _ in ops]

    if kind == 'linear':
        def fx(x, u):
            return A @ x + (0 if u is None else B @ u)

        def hx(x, u):
            return H @ x
    else:
        def fx(x, u):
            return A @ x + 0.3 * np.sin(x) + (0 if u is None else B @ u)

        def hx(x, u):
            return H @ np.tanh(0.3 * x) * 3.0 + 0.02 * (H @ x) ** 2

    return dict(n=n, m=m, algo=algo, rho=rho, r=r, fx=fx, hx=hx, x0=x0, P0=P0, Q=Q, R=R,
                ops=ops, zs=zs, us=us)


def build(pb, fx=None, hx=None):
    fx = fx or pb['fx']
    hx = hx or pb['hx']
    args = (fx, hx, pb['x0'].copy(), pb['P0'].copy(), pb['Q'].copy(), pb['R'].copy())
    if pb['algo'] == 'ckf':
        return CKF(*args)
    return RECKF(*args, rho=pb['rho'], r=pb['r'])


def apply(f, op, z, u):
    if 'p' in op:
        f.predict(u)
    if 'u' in op:
        f.update(z, u)


def check_healthy(f, pb, where):
    x = np.asarray(f.x, dtype=float)
    P = np.asarray(f.P, dtype=float)
    n = pb['n']
    assert x.shape == (n,) and P.shape == (n, n), where
    assert np.all(np.isfinite(x)), (where, x)
    assert np.all(np.isfinite(P)), (where, P)
    asym = np.linalg.norm(P - P.T)
    assert asym <= 1e-9 * np.linalg.norm(P), (where, asym, P)
    ev = np.linalg.eigvalsh(0.5 * (P + P.T))
    assert ev.min() > 0, (where, ev)


@SETTINGS
@given(pb=problems())
def test_random_problems_keep_x_P_finite_symmetric_pd(pb):
    f = build(pb)
    check_healthy(f, pb, 'init')
    for k, (op, z, u) in enumerate(zip(pb['ops'], pb['zs'], pb['us'])):
        apply(f, op, z, u)
        check_healthy(f, pb, f'op {k} {op}')
    assert isinstance(fallbacks(f), int)
    assert 0 <= fallbacks(f) <= pb['ops'].count('u') + pb['ops'].count('pu')
    if pb['algo'] == 'ckf' or math.isinf(pb['r']):
        assert fallbacks(f) == 0


# ==========================================================================
# bad inputs to predict/update: ValueError, state untouched
# ==========================================================================

def snapshot(f):
    return (np.array(f.x, copy=True), np.array(f.P, copy=True), np.array(f.Q, copy=True),
            np.array(f.R, copy=True), counters(f))


def fallbacks(f):
    # updates whose Eq. (27) bracket was not PD (RECKF; a CKF counts none)
    return f.robust_not_pd


def counters(f):
    return (f.robust_not_pd, f.robust_capped, f.innovation_rejections)


def assert_same(f, snap, where):
    x, P, Q, R, fb = snap
    assert np.array_equal(np.asarray(f.x), x), (where, f.x, x)
    assert np.array_equal(np.asarray(f.P), P), (where, f.P, P)
    assert np.array_equal(np.asarray(f.Q), Q), where
    assert np.array_equal(np.asarray(f.R), R), where
    assert counters(f) == fb, where


def bad_z_values(m, rng):
    out = []
    for bad in (math.nan, math.inf, -math.inf):
        z = rng.uniform(-1, 1, m)
        z[rng.integers(m)] = bad
        out.append((f'z with {bad}', z))
    out.append(('z too long', np.zeros(m + 1)))
    out.append(('z too short', np.zeros(m - 1)))
    out.append(('z column (m,1)', np.zeros((m, 1))))
    out.append(('z (2,m)', np.zeros((2, m))))
    if m > 1:
        out.append(('z scalar', 0.5))
    return out


def bad_u_values(rng):
    return [('u with nan', np.array([0.1, math.nan])), ('u with inf', np.array([math.inf, 0.0])),
            ('u with -inf', [0.0, -math.inf]), ('u of strings', ['a', 'b'])]


@st.composite
def problems_with_history(draw):
    pb = draw(problems())
    pb['n_hist'] = draw(st.integers(0, len(pb['ops'])))
    pb['bad_seed'] = draw(st.integers(0, 2 ** 16))
    return pb


def _run_bad_calls(pb, calls):
    """For each bad call: fresh filter, valid history, bad call raises ValueError,
    state unchanged; then the rest of the history equals an untouched twin."""
    h = pb['n_hist']
    hist = list(zip(pb['ops'], pb['zs'], pb['us']))
    for label, call in calls:
        f, twin = build(pb), build(pb)
        for op, z, u in hist[:h]:
            apply(f, op, z, u)
            apply(twin, op, z, u)
        snap = snapshot(f)
        with pytest.raises(ValueError):
            call(f)
        assert_same(f, snap, label)
        for op, z, u in hist[h:]:
            apply(f, op, z, u)
            apply(twin, op, z, u)
        assert_same(f, snapshot(twin), label + ' (after continuing)')


@pytest.mark.slow
@SETTINGS_BAD
@given(pb=problems_with_history())
def test_bad_z_and_u_raise_and_leave_state(pb):
    rng = np.random.default_rng(pb['bad_seed'])
    m = pb['m']
    good_z = np.zeros(m)
    calls = []
    for label, z in bad_z_values(m, rng):
        calls.append((label, lambda f, z=z: f.update(z)))
        calls.append((label + ' (with u)', lambda f, z=z: f.update(z, np.zeros(2))))
    for label, u in bad_u_values(rng):
        calls.append(('predict ' + label, lambda f, u=u: f.predict(u)))
        calls.append(('update ' + label, lambda f, u=u: f.update(good_z, u)))
    _run_bad_calls(pb, calls)


class Poison:
    """Wraps fx or hx; while armed, the k-th call returns a bad value."""

    def __init__(self, func, mode, k):
        self.func, self.mode, self.k = func, mode, k
        self.armed, self.calls = False, 0

    def __call__(self, x, u):
        y = np.asarray(self.func(x, u), dtype=float)
        if not self.armed:
            return y
        self.calls += 1
        if self.calls != self.k:
            return y
        if self.mode == 'nan':
            return np.full_like(y, math.nan)
        if self.mode == 'inf':
            y = y.copy()
            y[-1] = math.inf
            return y
        if self.mode == 'long':
            return np.concatenate([y, [0.0]])
        if self.mode == 'column':
            return y.reshape(-1, 1)
        if self.mode == 'short':
            return y[:-1]
        raise AssertionError(self.mode)


@SETTINGS_BAD
@given(pb=problems_with_history(), mode=st.sampled_from(['nan', 'inf', 'long', 'column', 'short']),
       which=st.sampled_from(['fx', 'hx']), k=st.integers(1, 9))
def test_bad_model_output_raises_and_leaves_state(pb, mode, which, k):
    h = pb['n_hist']
    hist = list(zip(pb['ops'], pb['zs'], pb['us']))
    n = pb['n']
    n_points = 2 * n if pb['algo'] == 'ckf' else 2 ** n      # (RECKF: + centre if rho > 1/2)
    k = (k - 1) % n_points + 1                                # the k-th point always exists
    pf, ph = Poison(pb['fx'], mode, k), Poison(pb['hx'], mode, k)
    f, twin = build(pb, pf, ph), build(pb)
    for op, z, u in hist[:h]:
        apply(f, op, z, u)
        apply(twin, op, z, u)
    snap = snapshot(f)
    (pf if which == 'fx' else ph).armed = True
    with pytest.raises(ValueError):
        if which == 'fx':
            f.predict(pb['us'][0])
        else:
            f.update(np.zeros(pb['m']), pb['us'][0])
    assert_same(f, snap, f'{which} {mode} at call {k}')
    pf.armed = ph.armed = False
    for op, z, u in hist[h:]:
        apply(f, op, z, u)
        apply(twin, op, z, u)
    assert_same(f, snapshot(twin), 'after continuing')


def _fixed_problem(n, m, algo, r=math.inf):
    rng = np.random.default_rng(100 * n + 10 * m + (algo == 'reckf'))
    U, _s, Vt = np.linalg.svd(rng.standard_normal((n, n)))
    A = (U * rng.uniform(0.6, 1.0, n)) @ Vt
    H = rng.standard_normal((m, n))
    ops = ['pu', 'p', 'u', 'pu']
    return dict(n=n, m=m, algo=algo, rho=1.5, r=r,
                fx=lambda x, u: A @ x + 0.3 * np.sin(x),
                hx=lambda x, u: H @ np.tanh(0.3 * x) * 3.0,
                x0=rng.uniform(-3, 3, n), P0=_spd(rng, n, 2.0, 0.1), Q=_spd(rng, n, 0.01, 0.1),
                R=_spd(rng, m, 0.5, 0.1), ops=ops, zs=[rng.uniform(-2, 2, m) for _ in ops],
                us=[None] * len(ops), n_hist=2)


FIXED = [(n, m, algo, r) for n in (1, 2, 3) for m in (1, 2) for algo, r in
         (('ckf', math.inf), ('reckf', math.inf), ('reckf', 1e-2))]
FIXED_IDS = [f'n{n}m{m}-{a}-r{r:g}' for n, m, a, r in FIXED]


@pytest.mark.parametrize('n,m,algo,r', FIXED, ids=FIXED_IDS)
def test_bad_z_and_u_fixed_cases(n, m, algo, r):
    """The same property on fixed problems, so that n = 1 (often a separate code
    path) and finite r are always covered, whatever hypothesis draws."""
    pb = _fixed_problem(n, m, algo, r)
    rng = np.random.default_rng(0)
    calls = []
    for label, z in bad_z_values(m, rng):
        calls.append((label, lambda f, z=z: f.update(z)))
    for label, u in bad_u_values(rng):
        calls.append(('predict ' + label, lambda f, u=u: f.predict(u)))
        calls.append(('update ' + label, lambda f, u=u: f.update(np.zeros(m), u)))
    _run_bad_calls(pb, calls)


@pytest.mark.parametrize('mode', ['nan', 'inf', 'long', 'column', 'short'])
@pytest.mark.parametrize('which', ['fx', 'hx'])
@pytest.mark.parametrize('n,m,algo,r', FIXED, ids=FIXED_IDS)
def test_bad_model_output_fixed_cases(n, m, algo, r, which, mode):
    """fx/hx returning a wrongly shaped ((n,1), (n+1,), (n-1,)) or non-finite
    result at the 2nd cubature point: ValueError, x, P, Q, R and
    the counters unchanged, and the filter continues like an untouched twin."""
    pb = _fixed_problem(n, m, algo, r)
    hist = list(zip(pb['ops'], pb['zs'], pb['us']))
    pf, ph = Poison(pb['fx'], mode, 2), Poison(pb['hx'], mode, 2)
    f, twin = build(pb, pf, ph), build(pb)
    for op, z, u in hist[:2]:
        apply(f, op, z, u)
        apply(twin, op, z, u)
    snap = snapshot(f)
    (pf if which == 'fx' else ph).armed = True
    with pytest.raises(ValueError):
        if which == 'fx':
            f.predict()
        else:
            f.update(np.zeros(m))
    assert_same(f, snap, f'{which} {mode}')
    pf.armed = ph.armed = False
    for op, z, u in hist[2:]:
        apply(f, op, z, u)
        apply(twin, op, z, u)
    assert_same(f, snapshot(twin), 'after continuing')


def test_exception_inside_fx_leaves_state():
    """Atomicity beyond ValueError: an exception raised by fx itself mid-way
    (here at the 2nd point) must not leave a half-done step behind."""
    for cls in (CKF, RECKF):
        state = {'n': 0, 'armed': False}

        def fx(x, u):
            if state['armed']:
                state['n'] += 1
                if state['n'] == 2:
                    raise RuntimeError('model failed')
            return 0.9 * x

        f = cls(fx, lambda x, u: x[:1], np.array([1.0, 2.0]), np.eye(2), 0.1 * np.eye(2),
                np.eye(1))
        f.predict()
        f.update(np.array([0.3]))
        snap = snapshot(f)
        state['armed'] = True
        with pytest.raises((RuntimeError, ValueError)):
            f.predict()
        assert_same(f, snap, cls.__name__)


# ==========================================================================
# bad constructor arguments
# ==========================================================================

def _lin(n, m):
    H = np.arange(1.0, m * n + 1).reshape(m, n) / (m * n)
    return (lambda x, u: 0.9 * x), (lambda x, u: H @ x)


def _good(n=2, m=2):
    return dict(x0=np.array([1.0, -2.0, 0.5][:n]),
                P0=np.diag([2.0, 1.0, 0.5][:n]) + 0.1,
                Q=np.eye(n) * 0.01,
                R=np.diag([0.5, 0.2, 0.3][:m]))


def _asym(M, rel=1e-3):
    M = M.copy()
    M[0, -1] += rel * np.abs(M).max()
    return M


BAD_CTOR = [
    ('x0 nan', 'x0', np.array([math.nan, 0.0])),
    ('x0 inf', 'x0', np.array([0.0, math.inf])),
    ('x0 column (n,1)', 'x0', np.zeros((2, 1))),
    ('x0 (2,2)', 'x0', np.zeros((2, 2))),
    ('x0 empty', 'x0', np.zeros(0)),
    ('x0 wrong length', 'x0', np.zeros(3)),
    ('P0 nan', 'P0', np.array([[1.0, math.nan], [math.nan, 1.0]])),
    ('P0 inf', 'P0', np.array([[math.inf, 0.0], [0.0, 1.0]])),
    ('P0 wrong shape', 'P0', np.eye(3)),
    ('P0 vector', 'P0', np.ones(2)),
    ('P0 non-square', 'P0', np.ones((2, 3))),
    ('P0 non-symmetric', 'P0', _asym(np.diag([2.0, 1.0]) + 0.1)),
    ('P0 indefinite', 'P0', np.array([[1.0, 2.0], [2.0, 1.0]])),
    ('P0 negative definite', 'P0', -np.eye(2)),
    ('P0 singular PSD', 'P0', np.array([[1.0, 1.0], [1.0, 1.0]])),
    ('P0 zero', 'P0', np.zeros((2, 2))),
    ('Q nan', 'Q', np.array([[math.nan, 0.0], [0.0, 1.0]])),
    ('Q wrong shape', 'Q', np.eye(3)),
    ('Q non-symmetric', 'Q', _asym(np.eye(2) * 0.01)),
    ('Q negative definite', 'Q', -0.01 * np.eye(2)),
    ('Q indefinite', 'Q', np.array([[0.01, 0.0], [0.0, -0.01]])),
    ('R nan', 'R', np.array([[math.nan, 0.0], [0.0, 1.0]])),
    ('R inf', 'R', np.array([[1.0, 0.0], [0.0, math.inf]])),
    ('R non-square', 'R', np.ones((2, 3))),
    ('R vector', 'R', np.ones(2)),
    ('R non-symmetric', 'R', _asym(np.diag([0.5, 0.2]))),
    ('R negative definite', 'R', -np.eye(2)),
    ('R indefinite', 'R', np.array([[0.5, 0.0], [0.0, -0.2]])),
]


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
@pytest.mark.parametrize('label,key,value', BAD_CTOR, ids=[b[0] for b in BAD_CTOR])
def test_constructor_refuses(cls, label, key, value):
    kw = _good()
    kw[key] = value
    fx, hx = _lin(2, 2)
    C = CKF if cls == 'ckf' else RECKF
    with pytest.raises(ValueError):
        C(fx, hx, kw['x0'], kw['P0'], kw['Q'], kw['R'])


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
@pytest.mark.parametrize('n', [1, 2, 3])
def test_constructor_accepts_valid_edge_cases(cls, n):
    """Q = 0 (PSD) and a singular PSD Q are valid; lists work as array-likes."""
    C = CKF if cls == 'ckf' else RECKF
    kw = _good(n, 1)
    fx, hx = _lin(n, 1)
    for Q in (np.zeros((n, n)), np.outer(np.ones(n), np.ones(n))):
        f = C(fx, hx, kw['x0'], kw['P0'], Q, kw['R'])
        f.predict()
        f.update(np.array([0.1]))
        assert np.all(np.isfinite(f.P))
    f = C(fx, hx, kw['x0'].tolist(), kw['P0'].tolist(), kw['Q'].tolist(), kw['R'].tolist())
    for attr in ('x', 'P', 'Q', 'R'):
        assert isinstance(getattr(f, attr), np.ndarray), attr


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
def test_R_size_mismatch_with_hx_is_refused(cls):
    """R (3x3) does not fit hx (m = 2): ValueError at construction or at the
    first update, and in the latter case the state is left as it was."""
    C = CKF if cls == 'ckf' else RECKF
    kw = _good(2, 2)
    fx, hx = _lin(2, 2)
    try:
        f = C(fx, hx, kw['x0'], kw['P0'], kw['Q'], np.eye(3))
    except ValueError:
        return
    f.predict()
    snap = snapshot(f)
    with pytest.raises(ValueError):
        f.update(np.zeros(2))
    assert_same(f, snap, 'R mismatch')
    with pytest.raises(ValueError):
        f.update(np.zeros(3))
    assert_same(f, snap, 'R mismatch, z of R size')


@pytest.mark.parametrize('cls', ['ckf', 'reckf'])
@pytest.mark.parametrize('n', [1, 2])
def test_filter_never_writes_into_callers_arrays(cls, n):
    C = CKF if cls == 'ckf' else RECKF
    kw = _good(n, 1)
    orig = {k: v.copy() for k, v in kw.items()}
    fx, hx = _lin(n, 1)
    f = C(fx, hx, kw['x0'], kw['P0'], kw['Q'], kw['R'])
    for _ in range(3):
        f.predict()
        f.update(np.array([1.0]))
    for k in kw:
        assert np.array_equal(kw[k], orig[k]), k


# ==========================================================================
# the core imports no ROS
# ==========================================================================

def _python(code):
    return subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, timeout=60)


def test_core_imports_no_ros():
    res = _python("import sys, reckf_ros.filters, reckf_ros.models; "
                  "bad = [m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.') "
                  "or m.startswith('rosidl') or m.endswith('_msgs') or m.startswith('rcl')]; "
                  "assert not bad, bad")
    assert res.returncode == 0, res.stderr


def test_filters_imports_numpy_and_stdlib_only():
    res = _python("import sys; before = set(sys.modules); import reckf_ros.filters; "
                  "new = {m.split('.')[0] for m in set(sys.modules) - before}; "
                  "extra = sorted(new - {'numpy', 'reckf_ros'} - set(sys.stdlib_module_names) "
                  "- {m for m in new if m.startswith('_')}); "
                  "assert not extra, extra")
    assert res.returncode == 0, res.stderr
