"""Eq. S13: the tyre's radius compliance learned from a load change at a stop;
Eq. S14: the loads from slips' own dependence on h through the loaded radius.

A cargo put in at a stop moves each wheel's static load; free rolling learns
its radius again, and the sum of the two radii's relative changes is
-kappa_R dW / 2 whatever the split between the axles.
"""
import math

import numpy as np
import pytest

from reckf_ros import models
from reckf_ros.estimators import CGEstimator
from reckf_ros.estimators.cg import AxleSample
from reckf_ros.estimators.radius_compliance import COMMON_IN_SUM, RadiusCompliance

G = 9.81
R0 = 0.305
KAPPA = 1.6e-6
CARGO = 250.0                     # kg, over the rear axle: the rear's wheels 1226 N each


def _learner(value=0.0, stddev=1e-6, common=2e-4):
    comp = RadiusCompliance(value, stddev, common, 16.0)
    comp.stop([R0, R0], [(2e-5) ** 2] * 2, 1270.0)
    return comp


def _rear_shrunk(kappa=KAPPA):
    return [R0, R0 * (1.0 - kappa * 0.5 * CARGO * G)]


def test_the_radii_learned_again_tell_the_compliance_with_the_variance_of_eq_s13():
    comp = _learner()
    radii, variances, w = _rear_shrunk(), [(2e-5) ** 2] * 2, [0.01, 0.01]
    shift = comp.measure(radii, variances, w, 1270.0 + CARGO, 5.0, G)
    half_dW = 0.5 * CARGO * G
    y = sum(math.log(R / R0) for R in radii)
    R_y = (2 * ((2e-5 / R0) ** 2) + sum(2e-5 ** 2 / R ** 2 for R in radii)
           + 2 * 0.01 ** 2 * 1e-12 * half_dW ** 2 + COMMON_IN_SUM * 4e-8
           + 1e-12 * 0.5 * (G * 5.0) ** 2)
    K = 1e-12 * -half_dW / (half_dW ** 2 * 1e-12 + R_y)
    assert comp.value == pytest.approx(K * y, rel=1e-9)
    assert comp.variance == pytest.approx((1.0 + K * half_dW) * 1e-12, rel=1e-9)
    assert shift == comp.value
    assert 1.2e-6 < comp.value < 1.6e-6 and comp.stddev < 0.5e-6
    # the radii's latest values are one measurement refined, not one more
    assert comp.measure(radii, variances, w, 1270.0 + CARGO, 5.0, G) == 0.0
    assert comp.variance == pytest.approx((1.0 + K * half_dW) * 1e-12, rel=1e-12)


def test_a_radius_change_the_load_does_not_explain_is_refused():
    """A tyre warming up grows both radii by 1 %: no load change gives that."""
    comp = _learner()
    assert comp.measure([R0 * 1.01] * 2, [(2e-5) ** 2] * 2, [0.0, 0.0],
                        1270.0 + CARGO, 5.0, G) == 0.0
    assert comp.value == 0.0 and comp.stddev == pytest.approx(1e-6)
    assert comp.refusals == 1


def test_without_a_weight_change_nothing_is_learned_and_exact_is_never_learned():
    comp = _learner()
    assert comp.measure(_rear_shrunk(), [(2e-5) ** 2] * 2, [0.0, 0.0], 1270.0, 5.0, G) == 0.0
    assert comp.stddev == pytest.approx(1e-6)
    exact = RadiusCompliance(KAPPA, 0.0, 2e-4, 16.0)
    exact.stop([R0, R0], [1e-10] * 2, 1270.0)
    assert not exact.pending


def _released(**params):
    est = CGEstimator({'tyre_radius_compliance_stddev': 1e-6, **params})
    tyres = est.tyres
    for r in tyres.radius:
        r.value, r.P = R0, (2e-5) ** 2
    tyres.set_load_point(1270.0, 1.015, 0.55, 0.0)
    tyres.release(1270.0, 1.015)
    return est, tyres


def test_the_compliance_is_learned_once_both_radii_are_learned_again():
    est, tyres = _released()
    tyres.radius[1].value = _rear_shrunk()[1]
    tyres._radius_learned = True
    tyres.unlearned = [0.01, 0.5]                # the rear not yet learned again
    assert tyres.learn_compliance(1520.0, 5.0) == 0.0
    tyres._radius_learned = True
    tyres.unlearned = [0.01, 0.04]
    assert tyres.learn_compliance(1520.0, 5.0) > 1e-6
    assert tyres.compliance.stddev < 0.5e-6
    # the band takes the learned stddev (S11's unit sensitivity times it)
    est.consider.radius_splits = [[3e4], [3e4], [3e4]]
    share = est.consider.variance(0, None, None, tyres.compliance.stddev)
    assert share == pytest.approx((3e4 * tyres.compliance.stddev) ** 2, rel=1e-12)
    assert share < (3e4 * 0.5e-6) ** 2
    # a live change of the compliance is a new prior
    est.set_params({'tyre_radius_compliance': 1e-6})
    assert est.tyres.compliance.value == 1e-6
    assert est.tyres.compliance.stddev == pytest.approx(1e-6)
    assert est.tyres.radius[1].value == pytest.approx(_rear_shrunk()[1])   # radii kept


# ------------- Eq. S14: the loads from slips follow h through the loaded radius
def _loads_at(est, raw, h, a_x):
    tyres = est.tyres
    tyres.set_load_point(1500.0, 1.1, h, a_x)
    s = tyres.loaded_slips(raw)
    tyre = tyres.tyre(s)
    loads = tyres.invert_loads(s, tyre)
    return loads, tyres.radius_loop_gains(s, tyres.load_slip_gains(s, loads, tyre))


@pytest.mark.parametrize('a_x, slips', [(2.0, (0.004, 0.006)), (-3.0, (-0.005, -0.003))])
def test_the_loop_gain_is_the_loads_from_slips_own_dependence_on_h(a_x, slips):
    """dz_i/dh (finite difference of the whole inversion) = G_i H_ih, in traction
    and in braking; the CG's filter then reads h by (1 - G_i) H_ih."""
    est = CGEstimator({'tyre_radius_compliance': KAPPA, 'tyre_load_sensitivity': 0.0})
    c = est.cfg
    v = 15.0
    force = 1500.0 if a_x > 0 else -2500.0
    raw = AxleSample(v, 0.02, v * (1 + slips[0]) / c.wheel_radius,
                     v * (1 + slips[1]) / c.wheel_radius, force, 0.8 * force, 0.0, 0.0)
    d = 1e-4
    (up, _), (down, _) = _loads_at(est, raw, 0.55 + d, a_x), _loads_at(est, raw, 0.55 - d, a_x)
    _, gains = _loads_at(est, raw, 0.55, a_x)
    H, c0 = models.axle_loads_linear(1500.0, a_x, c.wheelbase, c.gravity)
    for i, G in enumerate(gains):
        assert (up[i] - down[i]) / (2 * d) == pytest.approx(G * H[i][1], rel=0.02)
    H_eff, c_eff = models.radius_feedback_model(H, c0, gains, 0.55)
    for i, G in enumerate(gains):
        # a reversed reading (G > 1: small traction slips) is not taken
        assert H_eff[i][1] == pytest.approx((1.0 - min(G, 1.0)) * H[i][1], rel=1e-12, abs=1e-9)
        # the prediction at the estimate is unchanged
        x = (1.1, 0.55)
        assert (sum(Hij * xj for Hij, xj in zip(H_eff[i], x)) + c_eff[i]
                == pytest.approx(sum(Hij * xj for Hij, xj in zip(H[i], x)) + c0[i], rel=1e-12))
    # the CG's update takes it once h is estimated
    est._activate_height()
    est.mass = 1500.0
    est.tyres.set_load_point(1500.0, est.estimate, est.height, a_x)
    s = est.tyres.loaded_slips(raw)
    tyre = est.tyres.tyre(s)
    est._adaptive_R(s, est.tyres.invert_loads(s, tyre), tyre)
    H_used, _ = est.filter.h(np.array(est._model_inputs(a_x, s)))
    G_used = min(est.tyres.radius_loop_gains(s, est._slip_gains)[1], 1.0)
    assert G_used and H_used[1][1] == pytest.approx(
        (1.0 - G_used) * models.axle_loads_linear(1500.0, a_x, c.wheelbase, c.gravity)[0][1][1])
    if a_x > 0:
        assert gains[0] > 1.0 and H_eff[0][1] == 0.0       # the front's small slip
