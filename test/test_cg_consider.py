"""The biases the CG takes as exact, in a's and h's published stddev.

Eq. S5: the CG carries how much a and h follow the mass it is given, through
its own updates and the stiffness scale's, and adds (S sigma_m / m)^2 to their
published variances. Eq. S6: it carries the error the stiffness scale learned
so far leaves in them, T, and adds T^2."""
import math
import pathlib

import pytest

from cg_drive import MIXED, PROTOCOL, drive
from reckf_ros.estimators import CGEstimator
from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.replay import TRUTH_A
from synthetic import segments

ACCELERATION = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'acceleration'

FORCE, SECONDS = segments(*MIXED)
SAMPLES = list(drive(FORCE, SECONDS))


def _run(mass=1270.0, mass_stddev=None, scale_shares=None):
    """The mixed drive through a CG given ``mass``; ``scale_shares`` (a list)
    collects a's Eq. S6 share after each IMU sample."""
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
        if scale_shares is not None:
            scale_shares.append(abs(est.consider.scale[0]))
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
    s_a, s_h = base.consider.mass
    assert s_h == pytest.approx(fd_h, rel=0.05) and fd_h > 0.3
    assert abs(s_a - fd_a) < 0.02 and abs(fd_a) < 0.05
    assert base.tyres.stiffness.mass_sensitivity == pytest.approx(fd_c, rel=0.05)


def test_the_mass_stddev_widens_a_and_h_and_moves_nothing():
    est, est0 = _run(mass_stddev=25.0), _run()
    assert est.estimate == est0.estimate and est.height == est0.height
    s_a, s_h = est.consider.mass
    mu = 25.0 / 1270.0
    assert est.height_stddev ** 2 == pytest.approx(est0.height_stddev ** 2 + (s_h * mu) ** 2)
    assert est.stddev ** 2 == pytest.approx(est0.stddev ** 2 + (s_a * mu) ** 2)
    assert est.height_stddev ** 2 - est0.height_stddev ** 2 > 0.33 * est0.height_stddev ** 2


def test_a_bad_mass_stddev_is_refused_and_counted():
    est = CGEstimator(dict(PROTOCOL))
    for bad in (math.nan, -1.0, math.inf):
        assert not est.add_mass_stddev(0.0, bad)
    assert est.rejected['mass_stddev_invalid'] == 3 and est.mass_stddev is None


def test_h_fixed_again_keeps_a_s_share():
    est = _run(mass_stddev=25.0)
    s_a = est.consider.mass[0]
    est.set_params({'cg_height_stddev': 0.0})           # x = [a, h] -> [a]
    assert est.filter.n == 1 and est.consider.mass == [s_a]
    assert est.stddev > 0.0 and est.height_stddev == 0.0


# ------------------------------------------------------- Eq. S6: the stiffness scale
def _told_stiffness(factor, **sets):
    """bags/acceleration with both slip stiffnesses told ``factor`` x the configured
    28 (its 12 s never learn the scale: the CG's scale stays 1 +- 0.3)."""
    sets.update(slip_stiffness_front=28.0 * factor, slip_stiffness_rear=28.0 * factor)
    res = evaluate_bag(ACCELERATION, algorithms=('reckf',), sets=sets)['reckf']
    est = res.cg_estimator
    assert est.tyres.stiffness.updates == 0
    return est, float(res.cg.value[-1] - res.truth_at(TRUTH_A, res.cg.t)[-1])


@pytest.mark.slow
def test_the_carried_scale_error_is_the_finite_difference_one():
    """With the scale not learned, T / stiffness_scale_stddev is d a / d ln c:
    against two runs told the stiffness 5 % off either way (about -0.5 m)."""
    base, _ = _told_stiffness(1.0)
    up, _ = _told_stiffness(1.05)
    down, _ = _told_stiffness(1.0 / 1.05)
    fd = (up.estimate - down.estimate) / (2.0 * math.log(1.05))
    assert base.consider.scale[0] / 0.3 == pytest.approx(fd, rel=0.1) and fd < -0.3


@pytest.mark.slow
def test_a_stiffness_20_percent_off_stays_inside_a_s_band():
    """Told 22.4 instead of 28, a ends 14 cm off: inside its 2 sigma only with the
    scale's share (without it, and with the tyre's load sensitivity and radius
    compliance taken as exact, the band is 2 x 3.6 cm)."""
    est, error = _told_stiffness(0.8, tyre_load_sensitivity_stddev=0.0,
                                 tyre_radius_compliance_stddev=0.0)
    without = math.sqrt(est.stddev ** 2 - est.consider.scale[0] ** 2)
    assert abs(error) > 0.1
    assert abs(error) < 2.0 * est.stddev and abs(error) > 2.0 * without


def test_the_scale_share_shrinks_once_the_scale_is_learned():
    """On the mixed drive the scale is learned (1 +- 0.3 -> a few %): the share the
    early updates left decays with the later ones."""
    shares = []
    est = _run(scale_shares=shares)
    assert est.tyres.stiffness.updates > 0 and est.tyres.stiffness.stddev < 0.01
    assert max(shares) > 0.01 and shares[-1] < 0.1 * max(shares)
