"""The CG height's three corrections (issue 9: the drive's h was 8.4 cm short).

Synthetic drives (test/cg_drive.py), each test failing without its correction
(checked by removing each):

- the load transfer's driver is the ground force, not the body-mounted
  accelerometer (which reads its squat and dive: h came out short by g k);
- the tyre curve bends below its slope (the loads at braking slips came out
  3-9 % low, and h short), its peak friction learned from the sum of the loads;
- the gyro's pitch angle takes the grade and the body pitch off the
  accelerometer before the speed observer integrates it.
"""
import math

import numpy as np
import pytest

from cg_drive import MIXED, PROTOCOL, drive, run
from synthetic import segments
from reckf_ros.estimators import CGEstimator

#: MIXED with harder braking and acceleration: slips up to 0.03 on a 20 %-soft tyre
HARD = ((6.0, -250.0), (6.0, 2500.0), (5.0, 300.0), (4.0, -6000.0), (5.0, -250.0),
        (5.0, 3500.0), (4.0, -7000.0), (4.0, 1500.0))


def final(params=None, pieces=MIXED, **kw):
    force, seconds = segments(*pieces)
    est = CGEstimator({**PROTOCOL, **(params or {})})
    outs, truths = run(est, drive(force, seconds, **kw))
    return est, outs, truths


@pytest.mark.slow
def test_load_transfer_follows_the_ground_force_not_the_body_accelerometer():
    """A body-mounted IMU (1.5 deg/g: it reads a_x (1 + 0.026)). With the
    accelerometer as the transfer's driver h came out 3.2 cm short here; with
    the ground force 0.7 cm."""
    est, _, truths = final(h=0.65, pitch_gain=0.026)
    assert abs(est.height - 0.65) < 0.015
    assert abs(est.estimate - truths[-1]['a']) < 0.01


@pytest.mark.slow
def test_tyre_curve_bend_learned_from_the_sum_of_the_loads():
    """The true tyre bends (peak friction 0.8, slopes 20 % below the configured);
    the estimator starts from a friction of 1.3. Learned: mu 0.807, h within
    1 cm. With the linear tyre of Eq. (6) h is 7.5 cm short and a 1.3 cm long."""
    kw = dict(pieces=HARD, h=0.65, friction=0.8, stiffness_scale=0.8)
    est, _, truths = final({'tyre_friction': 1.3}, **kw)
    assert est.tyre_friction == pytest.approx(0.8, rel=0.05)
    assert est.friction.updates > 300
    assert est.stiffness_scale == pytest.approx(0.8, rel=0.03)
    assert abs(est.height - 0.65) < 0.02
    assert abs(est.estimate - truths[-1]['a']) < 0.01
    linear, _, _ = final({'tyre_friction': math.inf}, **kw)
    assert linear.height < 0.65 - 0.05
    level, _msg, values = est.diagnostics()
    assert float(values['tyre_friction']) == pytest.approx(est.tyre_friction, rel=1e-5)
    assert int(values['tyre_friction_updates']) == est.friction.updates


@pytest.mark.slow
def test_tyre_friction_not_learned_in_the_linear_window():
    """MIXED's slips stay below stiffness_max_slip: the bend keeps its prior."""
    est, _, _ = final({'tyre_friction': 1.0})
    assert est.friction.updates == 0 and est.tyre_friction == 1.0


@pytest.mark.slow
def test_learned_friction_outside_its_band_warns_and_is_not_used():
    est, _, _ = final({'tyre_friction': 1.0, 'tyre_friction_band': 1.1}, pieces=HARD,
                      friction=0.6, stiffness_scale=0.8)
    assert not est.friction.in_band and est.friction.used == est.friction.prior
    level, msg, _values = est.diagnostics()
    assert level == 'WARN' and 'tyre friction' in msg


def _grade(x):
    return 0.06 * math.sin(2.0 * math.pi * x / 400.0)


@pytest.mark.slow
def test_gyro_angle_takes_grade_and_pitch_off_the_speed_observer():
    """A road of +-6 % every 400 m, body IMU. The gyro's angle leaves the
    observer's offset nothing to follow: speed error 7.6 against 16.4 mm/s,
    h 2.1 against 6.9 cm short (the gyro's rate not fed: the estimator without it)."""
    results = {}
    for gyro in (True, False):
        est, outs, truths = final(h=0.65, grade=_grade, gyro=gyro, pitch_gain=0.026)
        errs = [o.extra['speed'] - tr['v'] for o, tr in zip(outs, truths)
                if o is not None and 'speed' in o.extra]
        results[gyro] = (math.sqrt(np.mean(np.square(errs))), est.height - 0.65)
    (rms_on, h_on), (rms_off, h_off) = results[True], results[False]
    assert rms_on < 0.6 * rms_off, results
    assert abs(h_on) < 0.03 < 0.05 < abs(h_off), results


def test_gyro_angle_restarts_with_the_time_handling():
    est = CGEstimator(PROTOCOL)
    est.add_pitch_rate(0.0, -0.01)
    est.add_imu(0.0, 0.0)
    est.add_pitch_rate(1.0, -0.01)
    est.add_imu(1.0, 0.0)
    assert est._gyro[2] == pytest.approx(0.01)
    assert not est.add_pitch_rate(1.5, math.nan)
    est.add_pitch_rate(10.0, 0.0)
    est.add_imu(10.0, 0.0)                   # a 9 s jump: the time handling restarts
    assert est._gyro is None or est._gyro[2] == 0.0
