"""The pitch gain's uncertainty in the mass's published stddev (Eq. S7): the mass
estimator carries the error a 1-sigma gain error at each update would leave in
[mu, d] and adds it to the published variance of mu; the value does not move."""
import math

import pytest

from mass_drive import drive, run
from reckf_ros.estimators import MassEstimator
from synthetic import segments

FORCE, SECONDS = segments((2, 0), (4, 2500), (3, 0), (4, -1500), (3, 1800), (4, -2000))
GAIN_STDDEV = 0.004


def _run(gain, gain_stddev=GAIN_STDDEV):
    """The mixed drive with the pitch gain held at ``gain`` and told ``gain_stddev``
    (both observers' own results replaced: the gain's error is then one constant)."""
    est = MassEstimator({'initial_mass': 800.0})
    def pitch():
        p = est.kinematics.p                 # (term, its variance, its signed stddev)
        return gain * p, (gain_stddev * p) ** 2, gain_stddev * p
    est._pitch = pitch
    _, m, _ = run(est, drive(FORCE, SECONDS, v0=15.0))
    return est, m[-1]


def test_the_carried_gain_share_is_the_finite_difference_one():
    """With one gain error throughout, the share is |dm/dk| sigma_k: against two
    runs with the gain 0.001 off either way."""
    est, _ = _run(0.0)
    _, up = _run(0.001)
    _, down = _run(-0.001)
    fd = abs(up - down) / 0.002 * GAIN_STDDEV
    share = float(est.diagnostics()[2]['pitch_gain_share'])
    assert share == pytest.approx(fd, rel=0.1) and fd > 1.0


def test_a_gain_told_exact_adds_nothing():
    """The share is the gain's stddev's: told 0, the band is the filter's alone."""
    est, _ = _run(0.0)
    est0, _ = _run(0.0, gain_stddev=0.0)
    share = float(est.diagnostics()[2]['pitch_gain_share'])
    assert est0.diagnostics()[2]['pitch_gain_share'] == '0'
    assert est.stddev > est0.stddev and share > 0.3 * est.stddev
