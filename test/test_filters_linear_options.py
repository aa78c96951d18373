"""LinearKF's options for the small filters: F, Q, R per call taken unchecked
(``check=False``), and a semi-definite P (a state of zero variance).

The small filters (:class:`~reckf_ros.signals.SpeedObserver`,
:class:`~reckf_ros.estimators.kinematic.KinematicObserver`, the tyre
calibrators) build F, Q and R at every step; unchecked they must give the
checked path's numbers bit for bit.
"""
import math

import numpy as np
import pytest

from reckf_ros.filters import LinearKF

P0 = [[0.04, 0.01, 0.0], [0.01, 0.09, 0.002], [0.0, 0.002, 0.0025]]


def _pair():
    return (LinearKF([1.0, 0.2, 0.01], P0, None, [[0.03 ** 2]]),
            LinearKF([1.0, 0.2, 0.01], P0, None, [[0.03 ** 2]]))


def test_unchecked_F_Q_x_R_give_the_checked_numbers_bit_for_bit():
    checked, unchecked = _pair()
    rng = np.random.default_rng(3)
    for k in range(50):
        dt, p = 0.01 * (1.0 + rng.uniform()), rng.normal()
        F = [[1.0, -dt, -p * dt], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        Q = [[(0.1 * dt) ** 2, 0.0, 0.0], [0.0, 1e-6 * dt, 0.0], [0.0, 0.0, 1e-8 * dt]]
        x = [checked.x_floats[0] + rng.normal() * dt, *checked.x_floats[1:]]
        checked.predict(F=np.array(F), Q=np.array(Q), x=np.array(x))
        unchecked.predict(F=F, Q=Q, x=tuple(x), check=False)
        R = [[(0.02 + 0.01 * rng.uniform()) ** 2]]
        z, H, c = [1.0 + rng.normal() * 0.02], [[1.0, 0.0, 0.0]], [0.1 * rng.normal()]
        checked.update(z, H=H, c=c, R=np.array(R))
        unchecked.update(z, H=H, c=c, R=R, check=False)
        assert unchecked.x_floats == checked.x_floats
        assert unchecked.P_floats == checked.P_floats


def test_R_given_to_update_holds_for_that_update_only():
    per_call, set_first = _pair()
    R = [[0.05 ** 2]]
    per_call.update([1.1], H=[[1.0, 0.0, 0.0]], R=R)
    set_first.set_noise(R=R)
    set_first.update([1.1], H=[[1.0, 0.0, 0.0]])
    assert per_call.x_floats == set_first.x_floats and per_call.P_floats == set_first.P_floats
    assert per_call.R[0, 0] == 0.03 ** 2                       # the filter's own R kept
    with pytest.raises(ValueError):
        per_call.update([1.1], H=[[1.0, 0.0, 0.0]], R=[[-1.0]])


def test_a_semidefinite_P_keeps_a_zero_variance_state_constant():
    f = LinearKF([1.0, 0.5], [[0.04, 0.0], [0.0, 0.0]], None, [[0.01]], semidefinite=True)
    for k in range(20):
        f.predict(F=[[1.0, -0.01], [0.0, 1.0]], Q=[[1e-4, 0.0], [0.0, 0.0]], check=False)
        assert f.update([1.0 + 0.01 * k], H=[[1.0, 0.0]])
    assert f.x_floats[1] == 0.5 and f.P_floats[1] == [0.0, 0.0]
    assert f.P_floats[0][0] > 0.0
    with pytest.raises(ValueError):                            # the default: P definite
        LinearKF([1.0, 0.5], [[0.04, 0.0], [0.0, 0.0]], None, [[0.01]])
    with pytest.raises(ValueError):                            # information form needs P^-1
        LinearKF([1.0], [[0.0]], None, [[0.01]], r=math.inf, semidefinite=True)
