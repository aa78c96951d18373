"""The load-sensitive tyre (``tyre_load_sensitivity``, models.load_sensitivity_factor).

A real tyre's slip stiffness per load grows with the load (beta about +0.2);
Eq. (6) takes it constant. Told beta = 0 on such tyres, the CG leans towards
the heavier axle and a load transfer comes out 1 + beta times too large.
"""

import math
import pathlib

import numpy as np
import pytest

from reckf_ros import models
from reckf_ros.estimators import CGEstimator
from reckf_ros.estimators.cg import AxleSample
from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.replay import TRUTH_A

C_X, F_ROLL = 28.0, 0.012
ACCELERATION = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'acceleration'


def test_the_factor_is_the_load_ratio_to_the_power_beta():
    assert models.load_sensitivity_factor(6000.0, 4000.0, 0.2) == pytest.approx(1.5 ** 0.2)
    assert models.load_sensitivity_factor(6000.0, 4000.0, 0.0) == 1.0
    assert models.load_sensitivity_factor(-5.0, 4000.0, 0.2) == 1.0      # no load: no factor


def _inverted(beta, true_loads, model_error):
    """The CG's loads from slips of a tyre with ``beta``, its model loads
    ``model_error`` x the true ones (Eq. 4-5 at a state not yet converged)."""
    est = CGEstimator({'tyre_load_sensitivity': beta, 'tyre_friction': math.inf})
    tyres = est.tyres
    mean = 0.5 * sum(true_loads)
    slips, forces = [], []
    for F in true_loads:
        k = models.load_sensitivity_factor(F, mean, beta)
        s = 0.006
        slips.append(s)
        forces.append((k * C_X * s + F_ROLL) * F)
    tyres.loads = tuple(model_error * F for F in true_loads)
    tyres.load_factors = tuple(models.load_sensitivity_factor(F, mean, beta)
                               for F in tyres.loads)
    sample = AxleSample(15.0, 0.02, 15.0 / 0.31, 15.0 / 0.31, forces[0], forces[1],
                        slips[0], slips[1])
    return tyres.invert_loads(sample, tyres.tyre(sample))


def test_the_inversion_is_exact_to_first_order_away_from_the_model_load():
    """The stiffness is taken at the model's load: without the 1/(1 + beta w)
    gain the inverted load would move 1 + beta w times as far from it as the
    true one (here 1.4 % off for a model 8 % off); with it, 0.05 %."""
    true = (8000.0, 4500.0)
    for F, got in zip(true, _inverted(0.2, true, 1.08)):
        assert abs(got / F - 1.0) < 6e-4
    for F, got in zip(true, _inverted(0.2, true, 1.0)):
        assert got == pytest.approx(F, rel=1e-12)


@pytest.fixture(scope='module')
def load_sensitive_acceleration(sim_bag):
    """The acceleration fixture's manoeuvre on tyres with beta = 0.2 (params.yaml: 0)."""
    return sim_bag('acceleration', '--with', 'tyre_load')


def _final_a_error(bag, beta):
    res = evaluate_bag(bag, algorithms=('reckf',), sets={'tyre_load_sensitivity': beta})['reckf']
    return float(res.cg.value[-1] - res.truth_at(TRUTH_A, res.cg.t)[-1])


@pytest.mark.slow
def test_told_the_tyre_s_load_sensitivity_a_holds(load_sensitive_acceleration, sim_bag):
    """The front axle carries 65 % of this car: told beta = 0, its loads come
    out (F_zf / mean)^0.2 = 1.06 x too large and a 5.3 cm short; told 0.2, a
    ends where the load-proportional tyre's run ends (+0.6 cm)."""
    plain = _final_a_error(sim_bag('acceleration'), 0.0)
    assert _final_a_error(load_sensitive_acceleration, 0.0) < plain - 0.04
    assert abs(_final_a_error(load_sensitive_acceleration, 0.2) - plain) < 0.005


# ------------------------------------------------- Eq. S8: beta's share of the stddev
def _told_beta(bag, beta):
    res = evaluate_bag(bag, algorithms=('reckf',), sets={'tyre_load_sensitivity': beta})['reckf']
    return res.cg_estimator, float(res.cg.value[-1])


@pytest.mark.slow
def test_the_carried_load_sensitivity_error_is_the_finite_difference_one():
    """T_beta / tyre_load_sensitivity_stddev is d a / d beta: against two runs
    told beta 0.05 off either way on the acceleration fixture (about +0.3 m:
    the front axle's 65 % of the weight)."""
    base, _ = _told_beta(ACCELERATION, 0.0)
    _, up = _told_beta(ACCELERATION, 0.05)
    _, down = _told_beta(ACCELERATION, -0.05)
    fd = (up - down) / 0.1
    sigma = base.params['tyre_load_sensitivity_stddev']
    assert abs(base.consider.tyre_load[0] / sigma) == pytest.approx(abs(fd), rel=0.1)
    assert abs(fd) > 0.2
    # told it exactly, nothing is added
    exact = CGEstimator({'tyre_load_sensitivity_stddev': 0.0})
    assert exact.consider.tyre_load == [0.0]


@pytest.mark.slow
def test_a_tyre_told_wrong_is_inside_the_band_with_s8(load_sensitive_acceleration):
    """beta 0.2 told 0 leaves a 5.3 cm short: inside its 2 sigma with S8, outside
    the band it has with tyre_load_sensitivity_stddev 0 (the radius compliance's
    share, S11, taken out too)."""
    def final(stddev):
        # (the scale is never learned in these 12 s: S6's +-30 % band taken out)
        res = evaluate_bag(load_sensitive_acceleration, algorithms=('reckf',),
                           sets={'tyre_load_sensitivity': 0.0, 'stiffness_scale_stddev': 0.0,
                                 'tyre_radius_compliance_stddev': 0.0,
                                 'tyre_load_sensitivity_stddev': stddev})['reckf']
        err = float(res.cg.value[-1] - res.truth_at(TRUTH_A, res.cg.t)[-1])
        return err, float(res.cg.stddev[-1])
    err, sd = final(0.1)
    err0, sd0 = final(0.0)
    assert err == pytest.approx(err0, abs=1e-9)          # S8 moves no value
    assert abs(err) < 2.0 * sd and abs(err0) > 2.0 * sd0


# ---------------------------------- the rolling radius's load dependence (tyre_radius)
def test_the_loaded_radius_shrinks_with_the_load_and_the_slips_follow():
    assert models.loaded_radius_factor(500.0, 1.6e-6) == pytest.approx(1.0 - 8e-4)
    assert models.loaded_radius_factor(500.0, 0.0) == 1.0
    est = CGEstimator({'tyre_radius_compliance': 1.6e-6})
    tyres = est.tyres
    tyres.set_load_point(1270.0, 1.015, 0.55, -3.0)          # braking: the front gains
    k_f, k_r = tyres.radius_factors
    assert k_f < 1.0 < k_r
    s = AxleSample(15.0, 0.02, 15.0 / 0.31, 15.0 / 0.31, -3000.0, -1000.0, 0.0, 0.0)
    got = tyres.loaded_slips(s)
    assert got.slip_f == pytest.approx(k_f - 1.0, rel=1e-9)        # omega R k / v - 1
    assert got.slip_r == pytest.approx(1.0 - 1.0 / k_r, rel=1e-9)  # 1 - v / (omega R k)
    plain = CGEstimator().tyres
    plain.set_load_point(1270.0, 1.015, 0.55, -3.0)
    assert plain.loaded_slips(s) is s
    est.set_params({'tyre_radius_compliance': 0.0})           # live, to 0
    tyres = est.tyres
    tyres.set_load_point(1270.0, 1.015, 0.55, -3.0)
    assert tyres.radius_factors == (1.0, 1.0) and tyres.loaded_slips(s) is s


@pytest.mark.slow
def test_told_the_radius_compliance_a_holds(sim_bag):
    """Driving, the rear gains load and its radius shrinks: told 0, its slips read
    high and its load low, a ends 4.4 cm short; told 1.6e-6, where the
    load-independent radius's run ends (+0.6 cm)."""
    plain = _final_a_error(sim_bag('acceleration'), 0.0)
    bag = sim_bag('acceleration', '--with', 'tyre_radius')

    def final(kappa):
        res = evaluate_bag(bag, algorithms=('reckf',),
                           sets={'tyre_radius_compliance': kappa})['reckf']
        return float(res.cg.value[-1] - res.truth_at(TRUTH_A, res.cg.t)[-1])
    assert final(0.0) < plain - 0.03
    assert abs(final(1.6e-6) - plain) < 0.005


def test_the_slip_noise_in_r_carries_the_inversion_s_gain():
    """The load used moves 1/(1 + beta w) as far as the inverted one: so does its
    slip noise, the slip term of R scaled by that gain squared."""
    def slip_terms(beta):
        est = CGEstimator({'tyre_load_sensitivity': beta, 'tyre_friction': math.inf})
        tyres = est.tyres
        tyres.set_load_point(1270.0, 1.015, 0.55, 2.0)
        s = AxleSample(15.0, 0.05, 15.0 / 0.31, 15.0 / 0.31, 1500.0, 1500.0, 0.006, 0.010)
        tyre = tyres.tyre(s)
        loads = tyres.invert_loads(s, tyre)
        est._adaptive_R(s, loads, tyre)
        base = est.cfg.load_noise_stddev ** 2
        return np.diag(est.filter.R) - base, tyres.inversion_gains, loads, tyre
    extra, gains, loads, tyre = slip_terms(0.2)
    f_roll = 0.012
    for i, (load, C, e) in enumerate(zip(loads, tyre[:2], tyre[3:])):
        d = load * C / (C * e + f_roll) * gains[i]
        assert extra[i] == pytest.approx(d * d * (0.05 / 15.0) ** 2, rel=1e-9)
    assert all(g < 1.0 for g in gains)


# ------------------------------ Eq. S11: the radius compliance's share of the stddev
@pytest.mark.slow
def test_the_carried_radius_compliance_error_is_the_finite_difference_one():
    """S_kappa, the carried unit sensitivity, is d a / d kappa_R: against the run
    told 1e-6 on the acceleration fixture (no stop: the transfer's share only;
    about +3 cm per 1e-6 /N)."""
    def run(kappa):
        res = evaluate_bag(ACCELERATION, algorithms=('reckf',),
                           sets={'tyre_radius_compliance': kappa,
                                 'tyre_radius_compliance_stddev': 1e-6})['reckf']
        return res.cg_estimator, float(res.cg.value[-1])
    base, a0 = run(0.0)
    _, a1 = run(1e-6)
    fd = (a1 - a0) / 1e-6
    assert fd > 2e4
    assert base.consider.radius[0] == pytest.approx(fd, rel=0.15)
    exact = CGEstimator({'tyre_radius_compliance_stddev': 0.0})
    assert exact.consider.radius == [0.0]
    # set to 0 live (ros2 param set), the shares go at once, not at the next update
    sd = base.stddev
    assert base.consider.tyre_load[0] != 0.0
    base.set_params({'tyre_radius_compliance_stddev': 0.0, 'tyre_load_sensitivity_stddev': 0.0})
    assert base.consider.radius == [0.0] and base.consider.tyre_load == [0.0]
    assert base.stddev < sd


# ------------------------ Eq. S12: the radii carried across a load change at a stop
def _stopped_tyres(**params):
    """A CG's tyre calibration at a stop of the 1270 kg car (a 1.015 m), driving
    off, then the estimates following a cargo over the rear axle (1520 kg, a 1.18)."""
    est = CGEstimator({'tyre_radius_compliance': 1.6e-6, **params})
    tyres = est.tyres
    tyres.set_load_point(1270.0, 1.015, 0.55, 0.0)
    tyres.release(1270.0, 1.015)
    return est, tyres


def _static(m, a, L=2.6, g=9.81):
    return np.array([m * g * (L - a) / L, m * g * a / L])


def test_after_a_stop_the_radii_follow_the_static_loads_and_widen():
    """The cargo raises the rear's static load: its radius shrinks by kappa_R x the
    wheel's share of the change, the front's barely moves, and each radius's
    variance grows by (sigma R dW / 2)^2, dW the weight's change (where it sits
    is not known yet), sigma^2 = sigma_kappa^2 + kappa_R^2 (the carry reads the
    split at a held back by the radius error: told 1.6e-6 exactly, the drive's
    h -6 ... -15 cm without kappa_R in sigma); before any stop the estimates'
    own convergence moves nothing."""
    est, tyres = _stopped_tyres(wheelbase=2.6, gravity=9.81)
    R0 = [r.value for r in tyres.radius]
    P0 = [r.P for r in tyres.radius]
    tyres.set_load_point(1520.0, 1.18, 0.58, 0.0)
    dF = 0.5 * (_static(1520.0, 1.18) - _static(1270.0, 1.015))
    assert dF[1] > 900.0 and abs(dF[0]) < 0.4 * dF[1]
    dW = 2.0 * dF.sum()
    for r, r0, p0, d in zip(tyres.radius, R0, P0, dF):
        assert r.value == pytest.approx(r0 * (1.0 - 1.6e-6 * d), rel=1e-12)
        sigma = math.hypot(est.cfg.tyre_radius_compliance_stddev, 1.6e-6)
        assert r.P == pytest.approx(p0 + (sigma * r0 * 0.5 * dW) ** 2,
                                    rel=1e-9)
    exact, tyres = _stopped_tyres(wheelbase=2.6, gravity=9.81, tyre_radius_compliance_stddev=0.0)
    tyres.set_load_point(1520.0, 1.18, 0.58, 0.0)
    for r, p0 in zip(tyres.radius, P0):
        assert r.P == pytest.approx(p0 + (1.6e-6 * r.value * 0.5 * dW) ** 2, rel=1e-3)
    assert tyres.unlearned_load_change == pytest.approx(tuple(dF), rel=1e-12)
    # the same estimates' convergence before the first stop carries nothing
    fresh = CGEstimator({'tyre_radius_compliance': 1.6e-6}).tyres
    fresh.set_load_point(800.0, 1.3, 0.55, 0.0)
    before = [r.value for r in fresh.radius]
    fresh.set_load_point(1520.0, 1.18, 0.58, 0.0)
    assert [r.value for r in fresh.radius] == before
    assert fresh.unlearned_load_change == (0.0, 0.0)


def test_only_the_radius_share_not_yet_learned_again_is_carried():
    """Free rolling after the stop learns each radius at the new load: its share
    from before the stop, w, falls by 1 - K H at each update, and a later move of
    the static load is carried only by w (carrying all of it fed a's own
    convergence back into the radii: drive told the compliance, a +8 cm)."""
    est, tyres = _stopped_tyres(tyre_radius_compliance_stddev=0.0)
    v = 15.0
    omega = v / tyres.radius[1].value
    s = AxleSample(v, 0.02, omega, omega, 0.0, 0.0, 0.0, 0.0)
    tyres.set_load_point(1270.0, 1.015, 0.55, 0.0)
    tyres.learn_radius(s)
    w = list(tyres.unlearned)
    assert 0.0 < w[1] < 1.0
    R1 = tyres.radius[1].value
    tyres.set_load_point(1520.0, 1.18, 0.58, 0.0)
    dF = 0.5 * (_static(1520.0, 1.18, est.cfg.wheelbase, est.cfg.gravity)
                - _static(1270.0, 1.015, est.cfg.wheelbase, est.cfg.gravity))
    assert tyres.radius[1].value == pytest.approx(R1 * (1.0 - 1.6e-6 * w[1] * dF[1]),
                                                  rel=1e-12)


def test_the_band_takes_the_weight_change_on_either_axle_while_a_has_not_found_it():
    """After a stop a is held back by the very radius error, so where the new load
    sits is not known: the radius share (S11) is carried with the estimated
    split and with all of the weight's change on each axle, and the band takes
    the largest (drive --with tyre_radius told 0: a within 2 sigma 0.77-0.84 ->
    0.83-0.89 of the time)."""
    est, tyres = _stopped_tyres(tyre_radius_compliance_stddev=1e-6)
    tyres.set_load_point(1520.0, 1.18, 0.58, 0.0)
    half = 0.5 * (sum(tyres.static_loads) - sum(tyres._stop_loads))
    assert half == pytest.approx(0.5 * 250.0 * est.cfg.gravity, rel=1e-9)
    assert tyres.unlearned_weight_change == ((half, 0.0), (0.0, half))
    c = est.consider
    c.radius_splits = [[1e4], [-3e4], [2e4]]
    assert c.radius == [-3e4]
    assert c.variance(0, None, None, 1e-6) == pytest.approx(
        c.scale[0] ** 2 + c.tyre_load[0] ** 2 + 0.03 ** 2, rel=1e-12)
