"""The offset's consider term (Eq. S2): where one force level leaves the
accelerometer offset inseparable from the mass, its physical range goes into
the published stddev, not the value."""
import math

import numpy as np

from reckf_ros.estimators import MassEstimator
from mass_drive import drive, run, trace

BIAS = 0.05          # m/s^2: 2.5 sigma of offset_stddev, 1 sigma of offset_consider_stddev


def _run(**params):
    """(t, mass, true mass, published stddev) of a 12 s constant push."""
    # a road-aligned IMU, said so: no pitch gain to consider (Eq. S7)
    est = MassEstimator({'initial_mass': 800.0, 'pitch_source': 'none', **params})
    return trace(est, drive(lambda t: 2000.0, 12.0, bias=BIAS, seed=4, v0=1.0))


def test_a_constant_force_bias_is_covered_by_the_consider_term_not_moved_into_the_value():
    """A 0.05 m/s^2 bias on a 12 s constant push: the mass ends ~3 % off (the data
    cannot tell the bias from the mass). With the consider term the final error is
    within 2 sigma; without it (offset_consider_stddev 0) it is outside, and the
    values are the same either way."""
    t, m, truth, sd = _run()
    t0, m0, _, sd0 = _run(offset_consider_stddev=0.0)
    assert np.array_equal(m, m0)
    err = m[-1] - truth[-1]
    assert abs(err) / truth[-1] > 0.015
    assert abs(err) < 2.0 * sd[-1]
    assert abs(err) > 2.0 * sd0[-1]
    late = t > 5.0
    cover = np.mean(np.abs(m[late] - truth[late]) < 2.0 * sd[late])
    cover0 = np.mean(np.abs(m0[late] - truth[late]) < 2.0 * sd0[late])
    assert cover > 0.9 > cover0


def test_the_consider_term_vanishes_once_changes_of_excitation_separate_the_offset():
    """Pushes of 2500 N, coasts and 1500 N: the data separate d, and the consider
    term adds under 10 % to the stddev at the end."""
    def force(t):
        return (2500.0, 0.0, 1500.0, 0.0)[int(t // 6) % 4]
    samples = list(drive(force, 48.0, bias=BIAS, seed=4, v0=15.0))
    ests = []
    for params in ({}, {'offset_consider_stddev': 0.0}):
        est = MassEstimator({'initial_mass': 800.0, **params})
        run(est, samples)
        ests.append(est)
    assert ests[0].stddev < 1.1 * ests[1].stddev
    assert math.isclose(ests[0].estimate, ests[1].estimate)
