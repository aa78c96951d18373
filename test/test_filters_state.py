"""The linear filter's state: floats inside, numpy arrays outside.

:class:`~reckf_ros.filters.LinearKF` (the estimators' filter) keeps ``x``,
``P``, ``y``, ``S`` and ``K`` as Python floats and builds an array when one
is read. Here:

* a run with list inputs (as the estimators pass them) reading every array at
  every step equals the cubature filter on the same linear model (CKF for
  ``r=None``, RECKF for a given r) to round-off, K included, and the accessors
  ``x_floats``, ``P_floats``, ``y_floats`` equal the arrays bit for bit;
* x, P, Q and R set from outside between steps, by the setters or by
  ``set_noise``, are what the next step uses (the arrays it hands out are
  copies: writes go through the setters);
* the random-walk time update is P + Q bit for bit.
"""
import math

import numpy as np
import pytest

from reckf_ros.filters import CKF, RECKF, LinearKF, identity

CLASSES = {'ckf': CKF, 'reckf': RECKF}
CASES = [('ckf', {}), ('ckf', {'gate': 1.0}), ('reckf', {}), ('reckf', {'r': 5.0}),
         ('reckf', {'r': 1e-3}), ('reckf', {'r': 0.5, 'inflation_cap': 0.5})]
CASE_IDS = [f'{c}-' + '-'.join(f'{k}{v:g}' for k, v in kw.items()) for c, kw in CASES]
SHAPES = [(1, 1, True), (2, 1, True), (1, 2, True), (2, 2, True), (3, 2, True)]  # n, m, linear


def problem(n, m, linear, seed):
    """A random walk x measured through h(x, u) = H(u) x + c(u) (a nonlinear h for
    n = m = 1 without ``hx_linear``); z and u as lists of floats."""
    rng = np.random.default_rng(seed)
    H0, H1, c0 = rng.standard_normal((m, n)), rng.standard_normal((m, n)), rng.standard_normal(m)

    def hx_linear(u):
        return (H0 + u[0] * H1).tolist(), (c0 * (1.0 + u[1])).tolist()

    def hx(X, u):
        if linear:
            H, c = hx_linear(u)
            return X @ np.array(H).T + c
        return np.tanh(X) * 2.0 + 0.1 * X ** 2

    C, D = rng.standard_normal((n, n)), rng.standard_normal((m, m))
    return dict(x0=rng.uniform(-1, 1, n), P0=C @ C.T / n + 0.3 * np.eye(n),
                Q=0.01 * np.eye(n), R=D @ D.T / m + 0.2 * np.eye(m), hx=hx,
                hx_linear=hx_linear if linear else None,
                zs=[rng.uniform(-2, 2, m).tolist() for _ in range(40)],
                us=[rng.uniform(-1, 1, 2).tolist() for _ in range(40)])


def linear_filter(cls, kw, pb):
    """The linear filter that computes what ``cls`` does on a linear model."""
    r = None if cls == 'ckf' else kw.get('r', math.inf)
    return LinearKF(pb['x0'], pb['P0'], pb['Q'], pb['R'], h=pb['hx_linear'], r=r,
                    gate=kw.get('gate'), inflation_cap=kw.get('inflation_cap'))


def pair(cls, kw, n, m, linear, seed):
    """The linear filter and the cubature filter on the same random walk, linear h."""
    pb = problem(n, m, linear, seed)
    slow = CLASSES[cls](identity, pb['hx'], pb['x0'], pb['P0'], pb['Q'], pb['R'],
                        vectorized=True, **kw)
    return pb, linear_filter(cls, kw, pb), slow


def assert_close(a, b, what):
    # closed form against the points: round-off only; without the cap Eq. (27)'s
    # bracket nears singular and P grows over the steps, amplifying either path's
    # round-off (as in test_filters_paths' closed-form test)
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max(), err_msg=what)


def assert_same_state(fast, slow, where):
    for name in ('x', 'P', 'y', 'S', 'K'):
        a = getattr(fast, name)
        assert isinstance(a, np.ndarray) and a.shape == getattr(slow, name).shape, name
        assert_close(a, getattr(slow, name), f'{name} at {where}')
    assert fast.nis == pytest.approx(slow.nis, rel=1e-10, abs=1e-10) or (
        math.isnan(fast.nis) and math.isnan(slow.nis)), where


def assert_accessors(f):
    """x_floats, P_floats, y_floats: tuples of Python floats, the arrays bit for bit."""
    x, P, y = f.x_floats, f.P_floats, f.y_floats
    assert type(x) is tuple and all(type(v) is float for v in x)
    assert all(type(v) is float for r in P for v in r)
    assert type(y) is tuple and all(type(v) is float for v in y)
    assert x == tuple(f.x.tolist()) and [list(r) for r in P] == f.P.tolist()
    assert y == tuple(f.y.tolist())


@pytest.mark.parametrize('cls,kw', CASES, ids=CASE_IDS)
@pytest.mark.parametrize('n,m,linear', SHAPES)
def test_float_state_equals_the_array_code(cls, kw, n, m, linear):
    pb, fast, slow = pair(cls, kw, n, m, linear, seed=7 * n + m)
    for k, (z, u) in enumerate(zip(pb['zs'], pb['us'])):
        for f in (fast, slow):
            f.predict()
        if k % 3 == 0:                 # the accessors before the arrays were built
            x, P, y = fast.x_floats, fast.P_floats, fast.y_floats
            assert (x, [list(r) for r in P], y) == (tuple(fast.x.tolist()), fast.P.tolist(),
                                                    tuple(fast.y.tolist()))
        assert [f.update(z, u) for f in (fast, slow)] in ([True, True], [False, False]), k
        if k % 2 == 0:                 # every array read, then the accessors
            assert_same_state(fast, slow, k)
            assert_accessors(fast)
        else:                          # the accessors first (the state still tuples)
            assert_accessors(fast)
            assert_same_state(fast, slow, k)
    counters = [(f.innovation_rejections, f.robust_capped, f.robust_not_pd) for f in (fast, slow)]
    assert counters[0] == counters[1]


@pytest.mark.parametrize('cls,kw', CASES[:3] + CASES[4:], ids=CASE_IDS[:3] + CASE_IDS[4:])
@pytest.mark.parametrize('n,m,linear', SHAPES)
def test_state_set_between_steps_is_what_the_next_step_uses(cls, kw, n, m, linear):
    """x and P set (x, P setters), Q and R set (setters, set_noise with and without
    the check): the next predict and update use them, in the linear filter as in
    the cubature filter."""
    pb, fast, slow = pair(cls, kw, n, m, linear, seed=11 * n + m)
    rng = np.random.default_rng(5)
    edits = [
        lambda f, a: setattr(f, 'P', f.P * a),
        lambda f, a: setattr(f, 'x', f.x - a),
        lambda f, a: setattr(f, 'x', f.x + a),
        lambda f, a: setattr(f, 'R', f.R * a),
        lambda f, a: f.set_noise(R=f.R * a, check=False),
        lambda f, a: setattr(f, 'Q', f.Q * a),
        lambda f, a: f.set_noise(Q=f.Q * a, check=False),
    ]
    for k, (z, u) in enumerate(zip(pb['zs'], pb['us'])):
        for f in (fast, slow):
            f.predict()
            f.update(z, u)
        edit, a = edits[k % len(edits)], float(rng.uniform(1.5, 3.0))
        for f in (fast, slow):
            edit(f, a)
        assert_same_state(fast, slow, k)
    probe = pb['zs'][0]                                   # the last edit is seen too
    for f in (fast, slow):
        f.predict()
        f.update(probe, pb['us'][0])
    assert_same_state(fast, slow, 'last')


@pytest.mark.parametrize('edit', ['P', 'R', 'R checked', 'Q', 'Q checked'])
def test_an_edit_changes_the_next_step(edit):
    """The edits above are not no-ops: each one moves the next step's result (so a
    filter reading stale rows would fail the test above)."""
    pb = problem(2, 1, True, seed=3)
    a, b = (linear_filter('reckf', {}, pb) for _ in range(2))
    for f in (a, b):
        f.predict()
        f.update(pb['zs'][0], pb['us'][0])
    {'P': lambda: setattr(b, 'P', b.P * 2.0),
     'R': lambda: b.set_noise(R=b.R * 2.0, check=False),
     'R checked': lambda: setattr(b, 'R', b.R * 2.0),
     'Q': lambda: b.set_noise(Q=b.Q * 2.0, check=False),
     'Q checked': lambda: setattr(b, 'Q', b.Q * 2.0)}[edit]()
    for f in (a, b):
        f.predict()
        f.update(pb['zs'][1], pb['us'][1])
    assert not np.allclose(a.P, b.P, rtol=1e-6, atol=0.0)


@pytest.mark.parametrize('n', [1, 2, 3])
def test_random_walk_predict_is_P_plus_Q(n):
    pb, fast, _ = pair('reckf', {}, n, 1, True, seed=n)
    for z, u in zip(pb['zs'][:5], pb['us'][:5]):
        fast.update(z, u)
        P = np.array(fast.P_floats)
        fast.predict()
        assert np.array_equal(fast.P, P + pb['Q']) and np.array_equal(fast.P, fast.P.T)
        assert fast.x_floats == tuple(fast.x.tolist())


def test_small_matrix_helpers():
    """The linear filter's helpers: the symmetric inverse is the symmetrised inverse
    bit for bit (None where that is, not positive definite), the products numpy's
    to round-off, for 1x1 to 3x3."""
    import reckf_ros.filters.linear as F
    rng = np.random.default_rng(21)
    for k in range(200):
        n = 1 + k % 3
        A = rng.standard_normal((n, n))
        A = A @ A.T + 0.1 * np.eye(n) if k % 4 else A      # PD, or anything
        B = rng.standard_normal((n, 2))
        rows = A.tolist()
        inv = F._inv(rows)
        if n <= 2:
            sym = F._inv(rows, symmetric=True)
            assert sym == (None if inv is None else F._symmetric(inv))
        if k % 4:
            np.testing.assert_allclose(inv, np.linalg.inv(A), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(F._mul_tn(rows, B.tolist()), A.T @ B, rtol=1e-13,
                                   atol=1e-14)
        np.testing.assert_allclose(F._mul(rows, B.tolist()), A @ B, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(F._mul_nt(B.T.tolist(), rows), B.T @ A.T, rtol=1e-13,
                                   atol=1e-14)
    assert F._inv([[1.0, 2.0], [2.0, 1.0]], symmetric=True) is None
