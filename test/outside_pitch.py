"""A straight drive whose body pitches on a suspension the estimator does not model.

40 s of force steps (±800…2500 N) on a flat road or a grade wave. The body's
pitch follows the ground force through a pitch mode of its own (frequency,
damping), scaled by an anti-squat share under drive and an anti-dive share
under braking; the accelerometer is body-mounted and the gyro reads the exact
body pitch rate (REP-103) plus the road's, noise and an optional bias.
``CASES`` are the bodies of docs/validation.md's table ("The gyro's pitch path
on suspensions the estimator does not model"); ``scripts/pitch_suspensions.py``
prints it.
"""
import math

import numpy as np

from mass_drive import run
from reckf_ros.estimators import MassEstimator
from synthetic import segments

P = dict(g=9.81, cd=0.30, area=2.2, rho=1.206, froll=0.012)
FORCE, SECONDS = segments((2, 0), (4, 2500), (3, 0), (4, -1500), (3, 1800), (3, -800),
                          (4, 1200), (4, -2000), (3, 0), (4, 2200))
#: the body's static pitch per g of ground force per mass under drive (1.5 deg / g)
PITCH_PER_G = math.radians(1.5)


def drive(gyro_bias=0.0, m=1270.0, dt=0.01, seed=7, v0=20.0, damping=0.3, anti_dive=0.5,
          freq=1.5, scale=1.0, anti_squat=1.0, grade=0.0, wave=300.0):
    """Yields mass_drive.run's samples; ``grade`` is the amplitude (rad) of a road
    pitch sin(2 pi x / ``wave``)."""
    rng = np.random.default_rng(seed)
    v, th, thd, x, road_prev = v0, 0.0, 0.0, 0.0, 0.0
    w0, k_acc = 2 * math.pi * freq, scale * PITCH_PER_G / P['g']
    for k in range(int(round(SECONDS / dt))):
        t = k * dt
        F = FORCE(t)
        road = grade * math.sin(2 * math.pi * x / wave)
        road_rate = (road - road_prev) / dt if k else 0.0
        road_prev = road
        acc = ((F - 0.5 * P['rho'] * P['cd'] * P['area'] * v * v) / m - P['g'] * P['froll']
               - P['g'] * math.sin(road))
        ground = F - m * P['g'] * P['froll']
        target = k_acc * (anti_dive if ground < 0 else anti_squat) * ground / m
        thd += (w0 * w0 * (target - th) - 2 * damping * w0 * thd) * dt
        th += thd * dt
        f = acc * math.cos(th) + P['g'] * math.sin(th + road)
        torques = np.full(4, F / 4 * 0.31) + 1.2 * acc / 0.31
        omegas = np.full(4, v / 0.31) + rng.normal(size=4) * 0.002
        vm = v + rng.normal() * 0.02 if k % 2 == 0 else None
        yield (t, torques, omegas, vm, f + rng.normal() * 0.15, m,
               -(thd + road_rate) + gyro_bias + rng.normal() * 0.002)
        v = max(0.0, v + acc * dt)
        x += v * dt


def final_error(body=None, **params):
    """(final relative mass error, the estimator) of a MassEstimator started at
    800 kg with ``params`` on the drive of ``body`` (``drive``'s keywords)."""
    est = MassEstimator({'initial_mass': 800.0, **params})
    _, m, truth = run(est, drive(**(body or {})), gyro=True)
    return (m[-1] - truth[-1]) / truth[-1], est


#: the static gain under drive in the estimator's unit: rad per m/s^2 of ground
#: force per m_ref (m_ref = initial_mass, 800 kg)
def static_gain(body=None) -> float:
    return (body or {}).get('scale', 1.0) * PITCH_PER_G / P['g'] * 800.0 / 1270.0


#: (label, drive keywords): docs/validation.md's rows
CASES = (
    ('1.5 Hz, damping 0.3, anti-dive', {}),
    ('1.5 Hz, damping 1.0, anti-dive', dict(damping=1.0)),
    ('1.5 Hz, damping 0.3', dict(anti_dive=1.0)),
    ('1.5 Hz, damping 1.0', dict(damping=1.0, anti_dive=1.0)),
    ('1.0 Hz, damping 0.3, anti-dive', dict(freq=1.0)),
    ('1.2 Hz, damping 0.6', dict(freq=1.2, damping=0.6, anti_dive=1.0)),
    ('3 deg/g: 1.5 Hz, damping 0.3', dict(scale=2.0, anti_dive=1.0)),
    ('3 deg/g: 1.3 Hz, damping 0.45', dict(scale=2.0, anti_dive=1.0, damping=0.45, freq=1.3)),
    ('3 deg/g: 1.15 Hz, damping 0.27', dict(scale=2.0, anti_dive=1.0, damping=0.27, freq=1.15)),
    ('3 deg/g: 1.8 Hz, damping 0.8', dict(scale=2.0, anti_dive=1.0, damping=0.8, freq=1.8)),
    ('3 deg/g: 1.6 Hz, damping 0.6, anti-dive', dict(scale=2.0, damping=0.6, freq=1.6)),
    ('3 deg/g: anti-dive 0.3, anti-squat 0.6', dict(scale=2.0, anti_dive=0.3, anti_squat=0.6)),
    ('3 % grade wave every 300 m, damping 0.3, anti-dive', dict(grade=0.03)),
    ('0.05 deg/s gyro bias, damping 0.3, anti-dive', dict(gyro_bias=math.radians(0.05))),
    ('seed 8, damping 0.5, anti-dive', dict(seed=8, damping=0.5)),
    ('no pitch', dict(scale=0.0)),
)
