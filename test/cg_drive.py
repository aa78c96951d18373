"""A synthetic drive for the CG tests: linear tyres, load transfer, tyre effects. Seeded.

Point-mass longitudinal dynamics with the estimators' physics, every effect
switchable: the ground (slip) force of each axle is F_x,i = C_true s_i F_z,i
(linear tyre, slope ``stiffness_scale`` x the configured 28), the force from
torque is that plus the rolling resistance f_roll F_z,i (a moment on the wheel,
as in the simulator), the loads follow Eq. (4)-(5) with the true a and h, the
wheel speeds follow Eq. (7) with the effective radius ``radius_scale`` x 0.31 m
(the torque lever stays 0.31 m), the wheel messages are stamped ``wheel_lag``
s before the IMU sample they precede. ``force(t)`` is the total ground force
(N); ``front_share(t)`` its front share (default: by load, same mu both axles).
"""

import numpy as np

V = dict(m=1270.0, a=1.015, L=2.91, h=0.55, R=0.31, J=1.2, g=9.81, C=28.0,
         cd=0.30, area=2.2, rho=1.206, froll=0.012)


def drive(force, seconds, v0=15.0, dt=0.01, seed=5, a=V['a'], h=V['h'], mass=V['m'],
          radius_scale=1.0, stiffness_scale=1.0, froll=V['froll'], front_share=None,
          wheel_lag=0.0, accel_noise=0.05, wheel_noise=0.002, speed_noise=0.01,
          speed_rate=2):
    """Yields (t, torques[4], omegas[4], t_wheel, v_measured or None, a_x, truth dict).

    ``a``, ``h`` and ``mass`` may be functions of t (a load change at a stop).
    """
    p = V
    rng = np.random.default_rng(seed)
    fn = (lambda x: x if callable(x) else (lambda t: x))
    a_of, h_of, m_of = fn(a), fn(h), fn(mass)
    R_eff = p['R'] * radius_scale
    C = p['C'] * stiffness_scale
    v = v0
    for k in range(int(round(seconds / dt))):
        t = k * dt
        m, a_t, h_t = m_of(t), a_of(t), h_of(t)
        F = force(t)
        drag = 0.5 * p['rho'] * p['cd'] * p['area'] * v * abs(v)
        acc = (F - drag) / m
        if v <= 0.0 and acc <= 0.0:        # standing
            acc, F = 0.0, 0.0
        f_zf, f_zr = (m * (p['g'] * (p['L'] - a_t) - h_t * acc) / p['L'],
                      m * (p['g'] * a_t + h_t * acc) / p['L'])
        share = f_zf / (f_zf + f_zr) if front_share is None else front_share(t)
        f_xf, f_xr = F * share, F * (1.0 - share)
        moving = v > 0.05
        omegas, torques = [], []
        for f_x, f_z in ((f_xf, f_zf), (f_xr, f_zr)):
            s = f_x / (C * f_z)
            w = (v / (1.0 - s) if s >= 0 else v * (1.0 + s)) / R_eff
            roll = froll * f_z if moving else 0.0
            tq = 0.5 * (f_x + roll) * p['R'] + p['J'] * acc / R_eff
            omegas += [w, w]
            torques += [tq, tq]
        # the wheel sample is taken wheel_lag before t (so it lags the IMU)
        w_lag = np.array(omegas) - wheel_lag * acc / R_eff
        omegas = w_lag + rng.normal(size=4) * wheel_noise
        torques = np.array(torques) + rng.normal(size=4) * 0.5
        vm = v + rng.normal() * speed_noise if k % speed_rate == 0 else None
        truth = dict(m=m, a=a_t, h=h_t, v=v, s_f=f_xf / (C * f_zf), s_r=f_xr / (C * f_zr))
        yield t, torques, omegas, t - wheel_lag, vm, acc + rng.normal() * accel_noise, truth
        v = max(0.0, v + acc * dt)


def run(est, samples, mass=None):
    """Feed a CGEstimator (mass: the true one unless given); returns (estimates, truths)."""
    outs, truths = [], []
    for t, torques, omegas, t_w, vm, a_x, truth in samples:
        est.add_wheel_torque(t_w, torques)
        est.add_wheel_speed(t_w, omegas)
        if vm is not None:
            est.add_velocity(t, vm)
        est.add_mass(t, truth['m'] if mass is None else mass)
        outs.append(est.add_imu(t, a_x))
        truths.append(truth)
    return outs, truths


PROTOCOL = dict(initial_front_axle_distance=1.455)

#: coast, accelerate, cruise, brake, coast, accelerate harder, brake harder (N of ground force)
MIXED = ((6.0, -250.0), (6.0, 1800.0), (5.0, 300.0), (4.0, -2500.0), (5.0, -250.0),
         (5.0, 3000.0), (4.0, -4000.0), (4.0, 1500.0))
