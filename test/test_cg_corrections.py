"""Each correction and gate of the CG update, on synthetic drives (test/cg_drive.py).

Every test here fails when its correction is deleted (checked by deleting it:
docs/estimators.md, 'CG').
"""

import pytest

from cg_drive import MIXED, PROTOCOL, drive, run
from synthetic import segments
from reckf_ros.estimators import CGEstimator
from reckf_ros.estimators.cg import AxleSample


def final(params=None, pieces=MIXED, **kw):
    force, seconds = segments(*pieces)
    est = CGEstimator({**PROTOCOL, **(params or {})})
    outs, truths = run(est, drive(force, seconds, **kw))
    return est, outs, truths


REAR_DRIVE = dict(front_share=lambda t: 0.2)     # 20/80 front/rear: unequal slips
OFF = {'stiffness_scale_stddev': 0.0, 'radius_prior_stddev': 0.0}


def test_rolling_resistance_in_the_load_inversion():
    """F_x from torque = C s F_z + f_roll F_z: without + f_roll the loads come out
    f_roll / (C s) too high, more so on the axle with the smaller slip (measured
    without it: +0.0125 m here)."""
    est, _, truths = final(OFF, **REAR_DRIVE)
    assert abs(est.estimate - truths[-1]['a']) < 0.007


def test_wheel_speed_carried_to_the_imu_stamp():
    """Wheel messages 7 ms older than the IMU sample: during braking the wheel
    has slowed by 7 ms x dw/dt since, a slip error of about 0.002."""
    pieces = ((4.0, -250.0), (6.0, -4500.0), (3.0, 2500.0), (6.0, -4500.0))
    est, _, truths = final({'stiffness_scale_stddev': 0.0, 'radius_prior_stddev': 0.0},
                           pieces=pieces, v0=25.0, wheel_lag=0.007)
    assert abs(est.estimate - truths[-1]['a']) < 0.01


def _sample(est, force_f, force_r, slip_f, slip_r, v=15.0):
    return AxleSample(v, 0.02, v / 0.31, v / 0.31, force_f, force_r, slip_f, slip_r)


def test_slip_force_sign_gate():
    """A slip of the other sign than its force is a radius or speed error, not
    the tyre: inverted, it is a negative load."""
    est = CGEstimator(PROTOCOL)
    assert est._gate(_sample(est, 800.0, 800.0, 0.004, 0.004)) is None
    assert est._gate(_sample(est, 800.0, 800.0, -0.004, 0.004)) == 'slip_force_sign_mismatch'
    assert est._gate(_sample(est, -800.0, -800.0, -0.004, 0.004)) == 'slip_force_sign_mismatch'


@pytest.mark.slow
def test_sign_gate_keeps_a_when_wheel_speeds_read_low_on_light_driving():
    """After a converged drive the wheel speeds read 0.5 % low (a tyre change, the
    radius learning off) on light driving (slip ~0.0035): the measured slips
    change sign. Gated, a holds; inverted, they would be negative loads."""
    force, seconds = segments(*(MIXED + ((20.0, 1200.0),)))
    est = CGEstimator({**PROTOCOL, 'radius_prior_stddev': 0.0, 'stiffness_scale_stddev': 0.0})
    t_low = seconds - 20.0
    samples = ((t, tq, w * (0.995 if t >= t_low else 1.0), tw, vm, ax, tr)
               for t, tq, w, tw, vm, ax, tr in drive(force, seconds))
    outs, truths = run(est, samples)
    before = [o.value for o, tr in zip(outs, truths) if o.t < t_low][-1]
    assert abs(before - truths[-1]['a']) < 0.01
    assert est.skipped['slip_force_sign_mismatch'] > 1000
    assert abs(est.estimate - truths[-1]['a']) < 0.02


def test_slip_precision_term_of_R():
    """With unequal slips the small one is the less precise load: R grows with
    (dF_z/ds sigma_v / v)^2 (measured without the term: +0.038 m here)."""
    est, _, truths = final(OFF, **REAR_DRIVE)
    assert abs(est.estimate - truths[-1]['a']) < 0.02
