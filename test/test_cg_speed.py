"""The CG's speed observer: the accelerometer offset (which holds g sin(grade))
drifts per metre driven (reckf_ros/estimators/cg_speed.py).

A grade that changes with distance, 3 % over 120 m at 20 m/s: the offset
follows it at g dG/ds v = 0.05 m/s^2 a second; an observer whose offset drifts
only in time lags it, and the lag is a speed error, a slip error of the CG.
"""
import math

import numpy as np

from reckf_ros.estimators.cg_speed import GradeSpeedObserver
from reckf_ros.signals import SpeedObserver

ARGS = (0.03, 0.10, 0.01, 0.05)      # the table's speed noise, accel noise, drift, offset


def _speed_errors(obs, seed=4):
    rng = np.random.default_rng(seed)
    dt, v, s = 0.01, 20.0, 0.0
    errs = []
    for k in range(3000):                      # 30 s, 600 m
        t = k * dt
        grade = 0.03 * math.sin(2 * math.pi * s / 240.0)
        a_true = 0.3 * math.sin(0.5 * t)
        # the accelerometer sees the road acceleration plus g sin(grade)
        obs.propagate(t, a_true + 9.81 * math.sin(math.atan(grade)) + rng.normal() * 0.05)
        if k % 2 == 0:
            obs.correct(t, v + rng.normal() * 0.03)
        if obs.v is not None and k > 500:
            errs.append(obs.v - v)
        v += a_true * dt
        s += v * dt
    return np.array(errs)


def test_the_offset_follows_a_grade_that_changes_with_distance():
    rms_time = np.sqrt(np.mean(_speed_errors(SpeedObserver(*ARGS)) ** 2))
    rms_dist = np.sqrt(np.mean(_speed_errors(GradeSpeedObserver(*ARGS, grade_drift=0.006)) ** 2))
    assert rms_dist < 0.7 * rms_time, (rms_dist, rms_time)


def test_no_grade_drift_at_a_stop():
    obs = GradeSpeedObserver(*ARGS, grade_drift=0.006)
    obs.correct(0.0, 0.0)
    p0 = obs.P[1][1]
    for k in range(1, 101):
        obs.propagate(k * 0.01, 0.0)
    assert math.isclose(obs.P[1][1] - p0, 0.01 ** 2 * 1.0, rel_tol=1e-6)   # the time term only
