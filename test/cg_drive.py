"""A synthetic drive for the CG tests: linear tyres, load transfer, tyre effects. Seeded.

Point-mass longitudinal dynamics with the estimators' physics, every effect
switchable: the ground (slip) force of each axle is F_x,i = C_true s_i F_z,i
(linear tyre, slope ``stiffness_scale`` x the configured 28), the force from
torque is that plus the rolling resistance f_roll F_z,i (a moment on the wheel,
as in the simulator), the loads move by h times the ground force over L
(moments about the contact patches, drag at CG height; Eq. 4-5 with it), the
wheel speeds follow Eq. (7) with the effective radius ``radius_scale`` x 0.31 m
(a number, or a pair (front, rear): tyres of two sizes; the torque lever stays
0.31 m), the wheel messages are stamped ``wheel_lag``
s before the IMU sample they precede. ``force(t)`` is the total ground force
(N); ``front_share(t)`` its front share (default: by load, same mu both axles).
``friction`` (default inf: linear) bends the tyre curve as the estimator's
model does, F_x/F_z = C s / (1 + (C s / 2 mu)^2) (``tyre.effective_slip``);
``pitch_gain`` makes the accelerometer body-mounted, reading a_x (1 + g k)
of the lagless squat and dive, k = ``pitch_gain`` / g.
"""

import math

import numpy as np

V = dict(m=1270.0, a=1.015, L=2.91, h=0.55, R=0.31, J=1.2, g=9.81, C=28.0,
         cd=0.30, area=2.2, rho=1.206, froll=0.012)


def drive(force, seconds, v0=15.0, dt=0.01, seed=5, a=V['a'], h=V['h'], mass=V['m'],
          radius_scale=1.0, stiffness_scale=1.0, froll=V['froll'], front_share=None,
          wheel_lag=0.0, accel_noise=0.05, wheel_noise=0.002, speed_noise=0.01,
          speed_rate=2, friction=math.inf, pitch_gain=0.0, grade=None, gyro=False):
    """Yields (t, torques[4], omegas[4], t_wheel, v_measured or None, a_x, truth dict).

    ``a``, ``h`` and ``mass`` may be functions of t (a load change at a stop);
    ``grade`` a function of the distance driven (tan of the road angle; the
    level IMU reads dv/dt + g sin(theta), the axles carry m g cos(theta)).
    ``gyro``: truth['pitch_rate'] is the IMU's angular_velocity.y (REP-103,
    nose down positive: the road's v dtheta/dx and the body's pitch rate, noise
    0.002 rad/s), which :func:`run` feeds.
    """
    p = V
    rng = np.random.default_rng(seed)
    fn = (lambda x: x if callable(x) else (lambda t: x))
    a_of, h_of, m_of = fn(a), fn(h), fn(mass)
    pair = radius_scale if isinstance(radius_scale, tuple) else (radius_scale, radius_scale)
    R_f, R_r = (p['R'] * scale for scale in pair)
    R_wheels = np.array([R_f, R_f, R_r, R_r])
    C = p['C'] * stiffness_scale
    v, x, phi_prev = v0, 0.0, None
    theta_of = (lambda x: 0.0) if grade is None else (lambda x: math.atan(grade(x)))
    for k in range(int(round(seconds / dt))):
        t = k * dt
        m, a_t, h_t = m_of(t), a_of(t), h_of(t)
        theta = theta_of(x)
        F = force(t)
        drag = 0.5 * p['rho'] * p['cd'] * p['area'] * v * abs(v)
        sf = (F - drag) / m                    # specific force: dv/dt + g sin(theta)
        acc = sf - p['g'] * math.sin(theta)
        if v <= 0.0 and acc <= 0.0:        # standing
            F = m * p['g'] * math.sin(theta)
            acc, sf = 0.0, p['g'] * math.sin(theta)
        # moments about the contact patches (drag at CG height): h times the ground force
        W = m * p['g'] * math.cos(theta)
        f_zf, f_zr = (W * (p['L'] - a_t) - h_t * F) / p['L'], (W * a_t + h_t * F) / p['L']
        share = f_zf / (f_zf + f_zr) if front_share is None else front_share(t)
        f_xf, f_xr = F * share, F * (1.0 - share)
        moving = v > 0.05
        omegas, torques = [], []
        for f_x, f_z, R_eff in ((f_xf, f_zf, R_f), (f_xr, f_zr, R_r)):
            s = slip_of(f_x / f_z, C, friction)
            w = (v / (1.0 - s) if s >= 0 else v * (1.0 + s)) / R_eff
            roll = froll * f_z if moving else 0.0
            tq = 0.5 * (f_x + roll) * p['R'] + p['J'] * acc / R_eff
            omegas += [w, w]
            torques += [tq, tq]
        # the wheel sample is taken wheel_lag before t (so it lags the IMU)
        w_lag = np.array(omegas) - wheel_lag * acc / R_wheels
        omegas = w_lag + rng.normal(size=4) * wheel_noise
        torques = np.array(torques) + rng.normal(size=4) * 0.5
        vm = v + rng.normal() * speed_noise if k % speed_rate == 0 else None
        truth = dict(m=m, a=a_t, h=h_t, v=v, s_f=slip_of(f_xf / f_zf, C, friction),
                     s_r=slip_of(f_xr / f_zr, C, friction))
        phi = pitch_gain / p['g'] * sf             # the body's squat and dive, rad
        if gyro:
            dtheta = (theta_of(x + 0.01) - theta_of(x - 0.01)) / 0.02 * v
            dphi = 0.0 if phi_prev is None else (phi - phi_prev) / dt
            truth['pitch_rate'] = -(dtheta + dphi) + rng.normal() * 0.002
        phi_prev = phi
        a_imu = sf + p['g'] * math.sin(phi) + rng.normal() * accel_noise
        yield t, torques, omegas, t - wheel_lag, vm, a_imu, truth
        x += v * dt
        v = max(0.0, v + acc * dt)


def slip_of(mu, C, friction):
    """The slip at which the tyre gives F_x/F_z = mu: mu / C for the linear tyre,
    else the smaller root of mu (1 + (C s / 2 friction)^2) = C s."""
    if math.isinf(friction) or mu == 0.0:
        return mu / C
    k = C * C / (4.0 * friction * friction)
    return (C - math.sqrt(C * C - 4.0 * k * mu * mu)) / (2.0 * k * mu)


def run(est, samples, mass=None):
    """Feed a CGEstimator (mass: the true one unless given); returns (estimates, truths)."""
    outs, truths = [], []
    for t, torques, omegas, t_w, vm, a_x, truth in samples:
        est.add_wheel_torque(t_w, torques)
        est.add_wheel_speed(t_w, omegas)
        if vm is not None:
            est.add_velocity(t, vm)
        if 'pitch_rate' in truth:
            est.add_pitch_rate(t, truth['pitch_rate'])
        est.add_mass(t, truth['m'] if mass is None else mass)
        outs.append(est.add_imu(t, a_x))
        truths.append(truth)
    return outs, truths


#: the estimator is told the synthetic drive's (linear) tyre; tests of the curve
#: give both the drive's ``friction`` and the estimator's ``tyre_friction``
#: the synthetic drive's tyre is Eq. (6)'s, load-proportional, and known to be
PROTOCOL = dict(initial_front_axle_distance=1.455, tyre_friction=math.inf,
                tyre_load_sensitivity=0.0, tyre_load_sensitivity_stddev=0.0)

#: coast, accelerate, cruise, brake, coast, accelerate harder, brake harder (N of ground force)
MIXED = ((6.0, -250.0), (6.0, 1800.0), (5.0, 300.0), (4.0, -2500.0), (5.0, -250.0),
         (5.0, 3000.0), (4.0, -4000.0), (4.0, 1500.0))
