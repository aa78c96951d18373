"""A synthetic drive for the mass tests: force schedule, load change, grade, sensor effects.

Point-mass longitudinal dynamics (Eq. 3 with a grade),
:math:`m \\dot v = F - \\tfrac12\\rho C_D A v^2 - m g f_{roll} - m g \\sin\\theta`,
a body accelerometer reading
:math:`f = \\dot v + g\\sin\\theta + b + g k a_{lag}` (pitch k rad per m/s^2,
first-order suspension lag; a_lag the ground force per unloaded mass: the
springs carry the load transfer h F / L, so cargo does not change the pitch
per newton), wheel speeds v / R_true (no slip: the mass does not
need it), torques F_i R + J dw/dt, the ground speed with white noise. Seeded.
"""
import math

import numpy as np

VEHICLE = dict(R=0.31, J=1.2, g=9.81, cd=0.30, area=2.2, rho=1.206, froll=0.012)


def drive(force, seconds, mass=1270.0, dt=0.01, seed=3, v0=0.0, grade=lambda x: 0.0,
          bias=0.0, pitch=0.0, pitch_lag=0.15, accel_noise=0.1, speed_noise=0.02,
          wheel_noise=0.002, radius_scale=1.0, speed_rate=2, gyro_noise=0.002,
          settle=lambda t: 0.0):
    """Yields (t, torques[4], omegas[4], v_measured or None, a_x, true mass, gyro y).

    ``mass`` may be a function of t (a load change, at a stop). ``grade(x)``
    is rise/run against distance. The body pitches by ``pitch`` rad per m/s^2
    of the lagged ground force (tyre force less rolling resistance) per m(0)
    (and ``settle(t)`` rad more: a
    load that tilts it); the gyro y reads the pitch rate of road and body
    (REP-103: nose-down positive). The ground speed comes every
    ``speed_rate``-th sample (50 Hz at dt = 0.01).
    """
    p = VEHICLE
    rng = np.random.default_rng(seed)
    m_of = mass if callable(mass) else (lambda t: mass)
    v, x, a_lag = v0, 0.0, 0.0
    theta_prev = None
    R_true = p['R'] * radius_scale
    m0 = m_of(0.0)
    for k in range(int(round(seconds / dt))):
        t = k * dt
        m = m_of(t)
        F = force(t)
        theta = math.atan(grade(x))
        drag = 0.5 * p['rho'] * p['cd'] * p['area'] * v * abs(v)
        acc = (F - drag) / m - p['g'] * (p['froll'] if v > 0 else 0.0) - p['g'] * math.sin(theta)
        if v <= 0.0 and acc < 0.0:       # standing: brakes hold, nothing moves
            acc, F_used = 0.0, 0.0
        else:
            F_used = F
        # the pitch follows the ground force (load transfer h F / L on fixed
        # springs), not the acceleration: per the unloaded mass m(0)
        ground = F_used - m * p['g'] * (p['froll'] if v > 0 else 0.0)
        a_lag += (ground / m0 - a_lag) * dt / pitch_lag
        body = pitch * a_lag + settle(t)
        f = acc + p['g'] * math.sin(theta) + bias + p['g'] * body
        total = theta + body
        rate = 0.0 if theta_prev is None else (total - theta_prev) / dt
        theta_prev = total
        omega = v / R_true
        torques = np.full(4, F_used / 4 * p['R']) + p['J'] * acc / R_true
        omegas = np.full(4, omega) + rng.normal(size=4) * wheel_noise
        vm = v + rng.normal() * speed_noise if k % speed_rate == 0 else None
        yield (t, torques, omegas, vm, f + rng.normal() * accel_noise, m,
               -rate + rng.normal() * gyro_noise)
        v = max(0.0, v + acc * dt)
        x += v * dt


def run(est, samples, spikes=None, gyro=False):
    """Feed an estimator; returns arrays t, estimate, true mass. ``spikes(k, a_x)``
    may change the IMU value of sample k; ``gyro``: the IMU has a pitch rate."""
    out_t, out_m, out_true = [], [], []
    for k, (t, torques, omegas, vm, a_x, m, q) in enumerate(samples):
        if gyro:
            est.add_pitch_rate(t, q)
        est.add_wheel_torque(t, torques)
        est.add_wheel_speed(t, omegas)
        if vm is not None:
            est.add_velocity(t, vm)
        if spikes is not None:
            a_x = spikes(k, a_x)
        e = est.add_imu(t, a_x)
        out_t.append(t)
        out_m.append(e.value)
        out_true.append(m)
    return np.array(out_t), np.array(out_m), np.array(out_true)


def trace(est, samples):
    """Feed an estimator (no gyro); returns arrays t, estimate, true mass, published
    stddev."""
    out = []
    for t, torques, omegas, vm, a_x, m, _ in samples:
        est.add_wheel_torque(t, torques)
        est.add_wheel_speed(t, omegas)
        if vm is not None:
            est.add_velocity(t, vm)
        e = est.add_imu(t, a_x)
        out.append((t, e.value, m, e.stddev))
    return tuple(np.array(col) for col in zip(*out))
