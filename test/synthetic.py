"""A consistent synthetic drive for estimator unit tests (exactly the filters' models).

Constant total tyre force split by axle load, linear tyres, no pitch: every
signal obeys Eq. (1)-(7) (corrected) exactly, plus seeded sensor noise.
"""
import numpy as np

from reckf_ros import models

TRUTH = dict(m=1270.0, a=1.015, L=2.91, h=0.55, R=0.31, J=1.2, g=9.81, Cx=28.0,
             cd=0.30, area=2.2, rho=1.206, froll=0.012)


def segments(*pieces):
    """[(seconds, total ground force N), ...] -> (force(t), duration): piecewise constant."""
    edges = np.cumsum([p[0] for p in pieces])

    def force(t):
        i = int(np.searchsorted(edges, t, side='right'))
        return pieces[min(i, len(pieces) - 1)][1]
    return force, float(edges[-1])


def drive(force=2000.0, v0=5.0, seconds=10.0, dt=0.01, seed=1, accel_noise=0.15,
          wheel_noise=0.005, speed_noise=0.02):
    """Yields (t, torques[4], omegas[4], v_measured, a_x_measured, true_v)."""
    p = TRUTH
    rng = np.random.default_rng(seed)
    v = v0
    for k in range(int(round(seconds / dt))):
        t = k * dt
        drag = models.drag_force(v, p['cd'], p['area'], p['rho'])
        acc = (force - drag) / p['m'] - p['g'] * p['froll']
        f_zf, f_zr = models.axle_loads(p['m'], p['a'], acc, p['L'], p['h'], p['g'])
        f_front = force * f_zf / (p['m'] * p['g'])
        f_rear = force - f_front
        s_f = f_front / (p['Cx'] * f_zf)
        s_r = f_rear / (p['Cx'] * f_zr)
        w_f = v / (1.0 - s_f) / p['R'] if force >= 0 else v * (1.0 + s_f) / p['R']
        w_r = v / (1.0 - s_r) / p['R'] if force >= 0 else v * (1.0 + s_r) / p['R']
        wheel_accel = acc / p['R']
        torques = np.array([f_front / 2, f_front / 2, f_rear / 2, f_rear / 2]) * p['R'] \
            + p['J'] * wheel_accel
        omegas = np.array([w_f, w_f, w_r, w_r]) + rng.normal(size=4) * wheel_noise
        yield (t, torques, omegas, v + rng.normal() * speed_noise,
               acc + rng.normal() * accel_noise, v)
        v += acc * dt


def feed(mass_est=None, cg_est=None, **kw):
    """Runs the estimators over a synthetic drive; returns the last estimates."""
    last_m = last_a = None
    for t, torques, omegas, v, a_x, _ in drive(**kw):
        for e in (mass_est, cg_est):
            if e is not None:
                e.add_wheel_torque(t, torques)
                e.add_wheel_speed(t, omegas)
                e.add_velocity(t, v)
        if mass_est is not None:
            last_m = mass_est.add_imu(t, a_x)
            if cg_est is not None:
                cg_est.add_mass(t, last_m.value)
        elif cg_est is not None:
            cg_est.add_mass(t, TRUTH['m'])
        if cg_est is not None:
            last_a = cg_est.add_imu(t, a_x)
    return last_m, last_a
