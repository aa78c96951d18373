"""The learned quantities of the CG estimator: rolling radius (per axle), stiffness scale, height.

Synthetic drives with the estimators' physics (test/cg_drive.py): each learned
value is checked against the truth, and each test fails when its learning is
removed.
"""

import pytest

from cg_drive import MIXED, PROTOCOL, V, drive, run
from synthetic import segments
from reckf_ros.estimators import CGEstimator


def final(params=None, pieces=MIXED, **kw):
    force, seconds = segments(*pieces)
    est = CGEstimator({**PROTOCOL, **(params or {})})
    outs, truths = run(est, drive(force, seconds, **kw))
    return est, outs, truths


@pytest.mark.slow
def test_rolling_radius_learned_per_axle_from_free_rolling():
    """Tyres 1.5 % larger than wheel_radius: learned from the coasting and
    cruising phases, and then the slips and a are right."""
    est, _, truths = final(radius_scale=1.015)
    for r in est.rolling_radius:
        assert r / (1.015 * V['R']) - 1.0 == pytest.approx(0.0, abs=3e-4)
    assert min(r.updates for r in est.radius) > 500
    assert abs(est.estimate - truths[-1]['a']) < 0.02
    off, _, _ = final({'radius_prior_stddev': 0.0}, radius_scale=1.015)
    assert abs(off.estimate - truths[-1]['a']) > 0.1      # what it costs unlearned


def test_each_axle_slip_uses_its_own_radius():
    """Rear tyres 1.5 % larger than the front ones (front as configured): each
    axle learns its own radius, and each slip of Eq. (7) is taken with it. With
    the rear slip on the front radius every rear slip is off by 0.015 (a hard
    braking's slip is 0.02), and a ends 0.35 m off."""
    est, _, truths = final(radius_scale=(1.0, 1.015))
    for r, scale in zip(est.rolling_radius, (1.0, 1.015)):
        assert r / (scale * V['R']) - 1.0 == pytest.approx(0.0, abs=3e-4)
    assert abs(est.estimate - truths[-1]['a']) < 0.02


def test_free_rolling_slip_is_not_taken_as_zero():
    """Coasting, the tyre still carries the rolling resistance and drag: its slip is
    (F_x/F_z - f_roll)/C_x, about -0.0007 here; taken as 0 it biases the radius
    by as much."""
    pieces = ((20.0, -250.0),)
    est, _, _ = final({'stiffness_scale_stddev': 0.0}, pieces=pieces, v0=20.0,
                      wheel_noise=0.0005, speed_noise=0.005)
    for r in est.rolling_radius:
        assert r / V['R'] - 1.0 == pytest.approx(0.0, abs=2e-4)


@pytest.mark.slow
def test_slip_stiffness_scale_learned_from_the_weight():
    """Tyres 25 % stiffer than configured: the two loads must add up to m g."""
    est, _, truths = final(stiffness_scale=1.25)
    assert est.stiffness_scale == pytest.approx(1.25, rel=0.03)
    assert abs(est.estimate - truths[-1]['a']) < 0.01
    # with a 40/60 torque split the slips differ, and a wrong scale moves a
    # (a converges first with the prior scale; it takes the second round to follow)
    off, _, _ = final({'stiffness_scale_stddev': 0.0}, stiffness_scale=1.25,
                      front_share=lambda t: 0.4, pieces=MIXED * 2)
    on, _, _ = final(stiffness_scale=1.25, front_share=lambda t: 0.4, pieces=MIXED * 2)
    assert abs(on.estimate - truths[-1]['a']) < 0.03 < 0.1 < abs(off.estimate - truths[-1]['a'])


def test_cg_height_learned_from_the_load_transfer_both_ways():
    est, _, truths = final(h=0.65)
    assert est.height == pytest.approx(0.65, abs=0.03)
    assert 0.0 < est.height_stddev < 0.03
    assert abs(est.estimate - truths[-1]['a']) < 0.01


def test_height_stays_at_its_prior_with_one_sign_of_acceleration():
    """Accelerating only, g a + h a_x is all the data say: h keeps its prior,
    and its stddev is the prior's (the truth, 0.1 m off, inside its 2 sigma)."""
    est, _, truths = final(pieces=((20.0, 2000.0),), v0=5.0, h=0.65)
    assert est.height == 0.55 and est.height_stddev == est.params['cg_height_stddev']
    assert abs(est.height - 0.65) < 2 * est.height_stddev
    assert est.filter.n == 1


def test_learned_value_outside_its_band_warns_and_is_not_used():
    est, _, _ = final(radius_scale=1.08)
    assert not est.radius[0].in_band and est.radius[0].used == V['R']
    level, msg, values = est.diagnostics()
    assert level == 'WARN' and 'rolling radius' in msg
    for key in ('rolling_radius_front', 'rolling_radius_front_stddev', 'rolling_radius_rear',
                'stiffness_scale', 'stiffness_scale_stddev', 'height', 'height_stddev'):
        assert key in values
    assert float(values['rolling_radius_front']) > 1.06 * V['R']


def test_cg_follows_a_load_change_at_a_stop():
    """Cargo behind the rear axle at a 5 s stop: a 1.015 -> 1.25 m, m 1270 -> 1520 kg.
    After the standstill the variance of a is raised again, and a follows."""
    pieces = MIXED[:4] + ((5.0, -1500.0), (6.0, -3000.0), (5.0, 0.0)) + MIXED[:4]
    force, seconds = segments(*pieces)
    t_on = sum(p[0] for p in pieces[:7])
    step = (lambda before, after: (lambda t: before if t < t_on - 2.0 else after))
    est = CGEstimator(PROTOCOL)
    outs, truths = run(est, drive(force, seconds, a=step(1.015, 1.25), mass=step(1270.0, 1520.0)))
    assert truths[int(t_on * 100) - 100]['v'] == 0.0            # it did stop
    assert est.standstill_releases == 1
    later = [o.value for o in outs if o.t > t_on + 10.0]
    assert abs(later[0] - 1.25) < 0.03 and abs(est.estimate - 1.25) < 0.02
