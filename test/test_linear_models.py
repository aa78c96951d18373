"""The estimators' linear measurement forms (``hx_linear``) are their models' h.

The mass filter's h (Eq. 3 in the scaled inverse mass, plus the offset d) and
the CG filter's h (Eq. 4-5, x = [a] or [a, h]) are linear in the state; the
estimators hand the filters ``hx_linear(u) -> (H, c)``, whose closed-form
moments are exact only if :math:`H x + c` is the same function as ``hx``.
Checked at random states and inputs, and that the filters use it.
"""
import numpy as np
import pytest

from reckf_ros import models
from reckf_ros.estimators import CGEstimator, MassEstimator


def test_inverse_mass_regressor_is_eq3():
    rng = np.random.default_rng(1)
    for _ in range(50):
        F, v, mu = rng.uniform(-8000, 8000), rng.uniform(-40, 40), rng.uniform(1e-4, 2e-3)
        consts = (rng.uniform(0, 0.5), rng.uniform(0, 3), 1.2, rng.uniform(0, 0.02), 9.81)
        k, c = models.inverse_mass_regressor(F, v, *consts)
        ref = models.longitudinal_acceleration_inverse_mass(mu, F, v, *consts)
        assert k * mu + c == pytest.approx(ref, rel=1e-13, abs=1e-13)


@pytest.mark.parametrize('fixed_h', [None, 0.55])
def test_axle_loads_linear_is_eq4_5(fixed_h):
    rng = np.random.default_rng(2)
    for _ in range(50):
        m, a_x, L, a, h = (rng.uniform(800, 3000), rng.uniform(-8, 8), rng.uniform(2, 4),
                           rng.uniform(0.5, 2), rng.uniform(0.3, 1.0))
        H, c = models.axle_loads_linear(m, a_x, L, 9.81, fixed_h)
        x = [a, h] if fixed_h is None else [a]
        got = np.array(H) @ np.array(x) + np.array(c)
        ref = models.axle_loads(m, a, a_x, L, h if fixed_h is None else fixed_h, 9.81)
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-9)


def _check(est, u, n):
    f = est.filter
    assert f.h is not None and f.n == n
    rng = np.random.default_rng(3)
    X = f.x + rng.standard_normal((7, n)) * np.sqrt(np.diag(f.P)) * 3
    H, c = f.h(np.array(u))
    hx = est._models()[1]                # the model's h, as the cubature filters get it
    np.testing.assert_allclose(X @ np.array(H).T + c, hx(X, np.array(u)), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize('algorithm', ['reckf', 'ckf'])
def test_mass_filter_linear_form_equals_hx(algorithm):
    est = MassEstimator({'algorithm': algorithm, 'drag_coefficient': 0.3,
                         'rolling_resistance': 0.012})
    _check(est, [3500.0, 17.0], 2)


@pytest.mark.parametrize('algorithm', ['reckf', 'ckf'])
def test_cg_filter_linear_form_equals_hx_with_and_without_height(algorithm):
    est = CGEstimator({'algorithm': algorithm})
    _check(est, [1500.0, 2.5], 1)
    est._activate_height()               # cg_height_stddev > 0 (the default): x = [a, h]
    _check(est, [1500.0, -3.0], 2)
