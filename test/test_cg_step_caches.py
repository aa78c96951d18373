"""What the CG step keeps precomputed is refreshed when what it follows changes.

Each test fails without its refresh: the calibrators' ``in_band``/``used``
(evaluated when ``value`` is set), the tuple of calibrators the step predicts
(re-made with the calibrators), the speed's stddev in each AxleSample.
"""

import math

import pytest

from cg_drive import MIXED, PROTOCOL, drive, run
from synthetic import segments
from reckf_ros.estimators import CGEstimator
from reckf_ros.estimators.tyre import RollingRadius, SlipStiffnessScale, TyreFriction


def test_calibrators_band_follows_every_value():
    """``used`` falls back when the value leaves the band, whether set or learned."""
    r = RollingRadius(0.31, 0.01, 1e-4, 0.05, 9.0)
    assert r.in_band and r.used == 0.31
    r.value = 0.31 * 1.08
    assert not r.in_band and r.used == 0.31
    r.value = 0.31 * 1.02
    assert r.in_band and r.used == 0.31 * 1.02
    s = SlipStiffnessScale(0.3, 1e-3, 2.0, 9.0)
    s.value = 2.5
    assert not s.in_band and s.used == 1.0
    s.value = 0.8
    assert s.in_band and s.used == 0.8
    f = TyreFriction(1.0, 0.3, 1e-3, 1.5, 9.0)
    f.value = 1.0 / 0.5 ** 2                 # mu = 0.5: outside [1/1.5, 1.5]
    assert not f.in_band and f.used == f.prior == 1.0
    f.value = 1.0 / 0.9 ** 2
    assert f.in_band and f.used == f.value
    linear = TyreFriction(math.inf, 0.3, 1e-3, 1.5, 9.0)
    assert linear.in_band and linear.used == 0.0


def test_a_learned_value_moves_used():
    """A Kalman step (``_correct``) changes ``used`` with the value."""
    r = RollingRadius(0.31, 0.01, 1e-4, 0.05, 1e9)
    assert r.update(15.0, 15.0 / 0.3, 0.0, 1e-6)
    assert r.used == r.value != 0.31
    assert r.update(15.0, 15.0 / 0.37, 0.0, 1e-8)    # beyond +5 %: the nominal radius
    assert not r.in_band and r.used == 0.31


def _drive(est, seconds=8.0):
    force, total = segments(*MIXED)
    samples = list(drive(force, total))
    return run(est, samples[:int(seconds * 100)])


@pytest.mark.parametrize('how', ['reset', 'set_params'])
def test_new_calibrators_are_the_ones_predicted(how):
    """After ``reset`` or a tyre parameter change the step predicts the new
    calibrators (their variance grows with time), not the old ones."""
    est = CGEstimator(PROTOCOL)
    _drive(est, 2.0)
    if how == 'reset':
        est.reset()
    else:
        est.set_params({'radius_process_noise': 2e-4})
    cals = (*est.radius, est.stiffness)
    P0 = [c.P for c in cals]
    est.add_mass(100.0, 1270.0)
    for k in range(11):                       # IMU only: predicted, never updated
        est.add_imu(100.0 + 0.01 * k, 0.0)
    for c, p0 in zip(cals, P0):
        assert c.updates == 0 and c.P == pytest.approx(p0 + c.q * 0.1, rel=1e-9)


def test_sample_carries_the_speed_stddev_of_its_stamp():
    """AxleSample.v_stddev is the observer's stddev after the sample's own step."""
    est = CGEstimator(PROTOCOL)
    seen = []
    make = est._axle_sample

    def spy(t, forces):
        s = make(t, forces)
        if s is not None:
            seen.append((s.v_stddev, est.speed.speed_stddev, s.v, est.speed.v))
        return s

    est._axle_sample = spy
    _drive(est, 4.0)
    assert len(seen) > 100
    assert all(a == b and v == w for a, b, v, w in seen)
    assert len({a for a, *_ in seen}) > 10            # it changes from sample to sample
