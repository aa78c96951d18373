"""No estimate that no vehicle can have: the state is projected back into its range."""
import math

import numpy as np

from reckf_ros.estimators import CGEstimator, MassEstimator
from synthetic import drive


def _published_masses(shift, **params):
    """The masses an estimator from 800 kg publishes when the IMU reads ``shift(t)`` off."""
    est = MassEstimator(dict(initial_mass=800.0, **params))
    out = []
    for t, torques, omegas, v, a_x, _ in drive(force=2000.0, seconds=3.0, seed=3):
        est.add_wheel_torque(t, torques)
        est.add_wheel_speed(t, omegas)
        est.add_velocity(t, v)
        out.append(est.add_imu(t, a_x + shift(t)).value)
    return est, np.array(out)


def test_a_wild_first_update_does_not_cross_zero_mass():
    """A 3 m/s^2 error in the first updates (inside the 4-sigma gate of the broad
    start) would move mu = m_ref/m past 0: the mass would be published negative,
    then at tens of tonnes, as on a noisy IMU from 800 kg."""
    est, m = _published_masses(lambda t: -3.0 if t < 0.3 else 0.0)
    assert est.constrained > 0
    assert np.all(m >= est.cfg.mass_min) and np.all(m <= est.cfg.mass_max)


def test_the_mass_range_is_a_parameter():
    est, m = _published_masses(lambda t: 3.0 if t < 0.3 else 0.0, mass_max=2000.0)
    assert m.max() <= 2000.0


def test_a_and_h_stay_inside_the_vehicle():
    est = CGEstimator({})
    L = est.cfg.wheelbase
    est.filter.x = np.array([-0.5 * L])               # as a wild update would leave it
    est._keep_physical()
    assert 0.0 < est.estimate < L and est.constrained == 1
    est._activate_height()
    est.filter.x = np.array([2.0 * L, -1.0])
    est._keep_physical()
    assert 0.0 < est.estimate < L and est.height > 0.0 and math.isfinite(est.height)
