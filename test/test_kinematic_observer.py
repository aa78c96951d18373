"""KinematicObserver on LinearKF equals the 3x3 algebra it was written with before."""
import numpy as np

from reckf_ros.estimators.kinematic import KinematicObserver

ARGS = dict(speed_noise=0.03, accel_noise=0.1, offset_stddev=0.3, grade_change=0.001,
            pitch_stddev=0.05, pitch_drift=0.001, pitch_lag=0.1)


def _hand_written(steps, a):
    """The observer's propagate / correct as hand-written floats (a reference)."""
    v = t = None
    c, kappa, p, f = 0.0, 0.0, 0.0, 0.0
    P = [[0.0] * 3, [0.0] * 3, [0.0, 0.0, a['pitch_stddev'] ** 2]]
    out = []
    for kind, tk, value, force in steps:
        if kind == 'imu':
            if t is None:
                t, f, p = tk, value, force
                continue
            dt, t = tk - t, tk
            p += dt / (a['pitch_lag'] + dt) * (force - p)
            f = value
            if v is None:
                continue
            v += (f - c - kappa * p) * dt
            b, cc = -dt, -p * dt
            r0 = [P[0][j] + b * P[1][j] + cc * P[2][j] for j in range(3)]
            n00 = r0[0] + b * r0[1] + cc * r0[2]
            P = [[n00 + (a['accel_noise'] * dt) ** 2, r0[1], r0[2]],
                 [r0[1], P[1][1] + a['grade_change'] ** 2 * abs(v) * dt, P[1][2]],
                 [r0[2], P[1][2], P[2][2] + a['pitch_drift'] ** 2 * dt]]
        elif v is None:
            v = value
            P = [[a['speed_noise'] ** 2, 0.0, 0.0], [0.0, a['offset_stddev'] ** 2, 0.0],
                 [0.0, 0.0, P[2][2]]]
        else:
            y = value - (v + (f - c - kappa * p) * (tk - t))
            s = P[0][0] + a['speed_noise'] ** 2
            k = [P[i][0] / s for i in range(3)]
            v, c, kappa = v + k[0] * y, c + k[1] * y, kappa + k[2] * y
            P = [[P[i][j] - k[i] * P[0][j] for j in range(3)] for i in range(3)]
        if v is not None:
            out.append((v, c, kappa, p, *P[0], P[1][1], P[1][2], P[2][2]))
    return out


def _steps(rng, n=3000):
    steps = []
    for k in range(n):
        t = k * 0.01
        force = 1.5 * np.sin(0.7 * t) + 0.8 * (k // 400 % 2)
        steps.append(('imu', t, force * 1.03 + 0.1 + rng.normal() * 0.1, force))
        if k % 4 == 1:
            steps.append(('speed', t + 0.003, 8.0 + 0.2 * np.sin(0.7 * t) + rng.normal() * 0.03,
                          0.0))
    return steps


def test_kinematic_observer_on_linear_kf_equals_the_hand_written_algebra():
    steps = _steps(np.random.default_rng(4))
    obs = KinematicObserver(**ARGS)
    got = []
    for kind, t, value, force in steps:
        if kind == 'imu':
            obs.propagate(t, value, force)
        else:
            obs.correct(t, value)
        if obs.v is not None:
            P = obs.P
            got.append((obs.v, obs.c, obs.kappa, obs.p, *P[0], P[1][1], P[1][2], P[2][2]))
    assert np.allclose(got, _hand_written(steps, ARGS), rtol=1e-10, atol=1e-15)
    assert obs.pitch_gain_variance == obs.P[2][2]


def test_a_pinned_pitch_gain_stays_pinned():
    """pitch_gain_stddev = 0 (and no drift): kappa is a known constant, its variance 0."""
    obs = KinematicObserver(**{**ARGS, 'pitch_stddev': 0.0, 'pitch_drift': 0.0})
    for kind, t, value, force in _steps(np.random.default_rng(5), 500):
        obs.propagate(t, value, force) if kind == 'imu' else obs.correct(t, value)
    assert obs.kappa == 0.0 and obs.P[2] == [0.0, 0.0, 0.0] and obs.applied_gain == 0.0
    assert obs.updates > 100


def test_a_refused_update_restarts_the_speed_and_is_counted():
    """A covariance gone non-positive makes the filter refuse the update (state
    kept). The ground speed must not raise out of the estimator (a node logged
    it as a traceback under a starved 1 kHz run): the observer starts its speed
    and offset again from that sample, keeps its gain, and counts it."""
    obs = KinematicObserver(**ARGS)
    for kind, t, value, force in _steps(np.random.default_rng(6), 200):
        obs.propagate(t, value, force) if kind == 'imu' else obs.correct(t, value)
    kappa, s = obs.kappa, obs.pitch_gain_variance
    P = obs.P
    P[1][1] = -1e-9                 # broken (the P setter refuses it; set underneath)
    obs.filter._P = P
    obs.correct(t + 0.01, 12.5)
    assert obs.failures == 1
    assert obs.v == 12.5 and obs.c == 0.0 and obs.kappa == kappa
    assert obs.pitch_gain_variance == s


def test_a_broken_gain_variance_is_not_kept_by_the_restart():
    obs = KinematicObserver(**ARGS)
    for kind, t, value, force in _steps(np.random.default_rng(7), 200):
        obs.propagate(t, value, force) if kind == 'imu' else obs.correct(t, value)
    P = obs.P
    P[2][2] = -1e-9
    obs.filter._P = P
    obs.correct(t + 0.01, 12.5)
    assert obs.failures == 1 and obs.pitch_gain_variance == ARGS['pitch_stddev'] ** 2
    obs.correct(t + 0.02, 12.5)                       # and the next update is taken
    assert obs.failures == 1
