"""The mass's uncertainty in a's and h's published stddev (Eq. S5): the CG carries
how much a and h follow the mass it is given, through its own updates and the
stiffness scale's, and adds (S sigma_m / m)^2 to their published variances."""
import math

import pytest

from cg_drive import MIXED, PROTOCOL, drive
from reckf_ros.estimators import CGEstimator
from synthetic import segments

FORCE, SECONDS = segments(*MIXED)
SAMPLES = list(drive(FORCE, SECONDS))


def _run(mass=1270.0, mass_stddev=None):
    est = CGEstimator(dict(PROTOCOL))
    for t, torques, omegas, t_w, vm, a_x, _ in SAMPLES:
        est.add_wheel_torque(t_w, torques)
        est.add_wheel_speed(t_w, omegas)
        if vm is not None:
            est.add_velocity(t, vm)
        est.add_mass(t, mass)
        if mass_stddev is not None:
            est.add_mass_stddev(t, mass_stddev)
        est.add_imu(t, a_x)
    return est


def test_the_carried_sensitivity_is_the_finite_difference_one():
    """d h / d ln m carried by the updates against two runs given the mass 1 % off
    either way: the stiffness scale learned from the weight follows the mass, so
    the load transfer, which does not hold m, takes the error (h about +0.52 m per
    unit of ln m), and a barely moves."""
    base, up, down = _run(), _run(1270.0 * 1.01), _run(1270.0 / 1.01)
    step = 2.0 * math.log(1.01)
    fd_a = (up.estimate - down.estimate) / step
    fd_h = (up.height - down.height) / step
    fd_c = (up.stiffness_scale - down.stiffness_scale) / step
    s_a, s_h = base._mass_sensitivity
    assert s_h == pytest.approx(fd_h, rel=0.05) and fd_h > 0.3
    assert abs(s_a - fd_a) < 0.02 and abs(fd_a) < 0.05
    assert base.tyres.stiffness.mass_sensitivity == pytest.approx(fd_c, rel=0.05)


def test_the_mass_stddev_widens_a_and_h_and_moves_nothing():
    est, est0 = _run(mass_stddev=25.0), _run()
    assert est.estimate == est0.estimate and est.height == est0.height
    s_a, s_h = est._mass_sensitivity
    mu = 25.0 / 1270.0
    assert est.height_stddev ** 2 == pytest.approx(est0.height_stddev ** 2 + (s_h * mu) ** 2)
    assert est.stddev ** 2 == pytest.approx(est0.stddev ** 2 + (s_a * mu) ** 2)
    assert est.height_stddev > 1.2 * est0.height_stddev


def test_a_bad_mass_stddev_is_refused_and_counted():
    est = CGEstimator(dict(PROTOCOL))
    for bad in (math.nan, -1.0, math.inf):
        assert not est.add_mass_stddev(0.0, bad)
    assert est.rejected['mass_stddev_invalid'] == 3 and est.mass_stddev is None


def test_h_fixed_again_keeps_a_s_share():
    est = _run(mass_stddev=25.0)
    s_a = est._mass_sensitivity[0]
    est.set_params({'cg_height_stddev': 0.0})           # x = [a, h] -> [a]
    assert est.filter.n == 1 and est._mass_sensitivity == [s_a]
    assert est.stddev > 0.0 and est.height_stddev == 0.0
