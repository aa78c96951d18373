"""Estimators that know about the turn (issue 15): the IMU's a_y and gyro and the
steering joints read, each wheel's ground speed (Eq. 15.1), the lateral gate
(Eq. 15.2) and the pitch path that an outside suspension does not fool. Each
test fails without its correction (say which, in its docstring); synthetic and
fast."""
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from reckf_ros import parameters
from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.estimators import cg as cg_mod
from reckf_ros.estimators.lateral import LateralInputs
from reckf_ros.nodes.conversions import MessageFeeder
import outside_pitch
from mass_drive import drive, run
from synthetic import segments

JOINTS = parameters.DEFAULT_WHEEL_JOINTS
STEER = ['front_left_steering_joint', 'front_right_steering_joint']
R, L, TF, TR = 0.31, 2.91, 1.54, 1.53


def _imu(t, a_x, a_y=0.0, w=(0.0, 0.0, 0.0), acc_cov=0.0, gyro_cov=4e-6):
    sec, ns = divmod(round(t * 1e9), 10 ** 9)
    return NS(header=NS(stamp=NS(sec=sec, nanosec=ns)),
              linear_acceleration=NS(x=a_x, y=a_y, z=9.81),
              linear_acceleration_covariance=[acc_cov] + [0.0] * 8,
              angular_velocity=NS(x=w[0], y=w[1], z=w[2]),
              angular_velocity_covariance=[gyro_cov] + [0.0] * 8)


def _joints(t, velocity, position=(), names=JOINTS):
    sec, ns = divmod(round(t * 1e9), 10 ** 9)
    return NS(header=NS(stamp=NS(sec=sec, nanosec=ns)), name=list(names),
              velocity=list(velocity), effort=[], position=list(position))


# ----------------------------------------------------------------- the inputs
def test_imu_lateral_fields_read_only_when_their_covariance_says_so():
    est = CGEstimator()
    feed = MessageFeeder(est)
    feed.imu(_imu(1.0, 0.1, a_y=2.0, w=(0.01, 0.02, 0.3)))
    assert est.lateral.yaw == (1.0, 0.3) and est.lateral.accel == [1.0, 2.0]
    est = CGEstimator()
    MessageFeeder(est).imu(_imu(1.0, 0.1, a_y=2.0, w=(0.0, 0.0, 0.3), acc_cov=-1.0,
                                gyro_cov=-1.0))
    assert est.lateral.yaw is None and est.lateral.accel is None


def test_steering_joints_read_from_the_wheel_speed_positions():
    est = CGEstimator({'steering_joints': STEER, 'filter_rate': 0.0})   # each message applied
    feed = MessageFeeder(est)
    feed.wheel_speed(_joints(1.0, [50.0] * 4 + [0.0, 0.0], [0.0] * 4 + [0.12, 0.10],
                             JOINTS + STEER))
    assert est.wheels.steering == (1.0, 0.12, 0.10) and est.wheels.omega == [50.0] * 4
    # a message without them: its wheel speeds still count, the steering is refused
    feed.wheel_speed(_joints(1.01, [51.0] * 4))
    assert est.wheels.omega == [51.0] * 4 and est.rejected['steering_position_array_short'] == 1
    with pytest.raises(ValueError):
        parameters.coerce('steering_joints', ['only_one'])
    assert parameters.coerce('steering_joints', None) == []     # rcl's empty YAML list


# ------------------------------------------------------- wheel ground speed
def _steady_turn(v, r, steer=None):
    """Pure rolling in a steady turn: each wheel's speed is its own ground speed
    (Eq. 15.1 written out independently: the wheel centre's velocity on its heading)."""
    half_f, half_r = 0.5 * r * TF, 0.5 * r * TR
    if steer is None:
        front = [v - half_f, v + half_f]
    else:          # the centre of each front wheel moves at (v -+ r T/2, r L) (rear: no slip)
        front = [math.hypot(v - half_f, r * L) * math.cos(math.atan2(r * L, v - half_f) - d_)
                 for d_ in steer[:1]] + \
                [math.hypot(v + half_f, r * L) * math.cos(math.atan2(r * L, v + half_f) - d_)
                 for d_ in steer[1:]]
    return [s / R for s in front + [v - half_r, v + half_r]]


def _lateral(**kw):
    cfg = parameters.config(parameters.CgNodeConfig, parameters.resolve(
        parameters.CG, {'track_width_front': TF, 'track_width_rear': TR, **kw}))
    return LateralInputs(cfg)


def test_each_wheel_rolls_at_its_own_ground_speed_in_a_turn():
    """Without the r T/2 terms the inner wheels' slips read -rT/(2v): -0.078 here
    (5 m/s, r = 0.5 rad/s), seven times a braking slip."""
    lat = _lateral()
    lat.add_yaw_rate(1.0, 0.5)
    omegas = _steady_turn(5.0, 0.5)
    speeds = lat.wheel_ground_speeds(1.0, 5.0)
    assert [w * R for w in omegas] == pytest.approx(speeds, abs=1e-12)
    assert speeds[0] == pytest.approx(5.0 - 0.25 * TF) and speeds[3] == pytest.approx(
        5.0 + 0.25 * TR)
    # REP-103: a right-hand turn (r < 0) makes the left wheels the outer ones
    lat.add_yaw_rate(1.0, -0.5)
    assert lat.wheel_ground_speeds(1.0, 5.0)[2] > 5.0
    lat.add_yaw_rate(1.0, 0.0)
    assert lat.wheel_ground_speeds(1.0, 5.0) is None       # straight: the wheels roll at v


def _cg_sample(params, v, r, steer, omegas):
    est = CGEstimator({'track_width_front': TF, 'track_width_rear': TR, **params})
    est.add_mass(0.0, 1270.0)
    est.speed.v, est.speed.P = v, np.diag([1e-4, 1e-4])
    est.add_yaw_rate(1.0, r)
    if steer is not None:
        est.add_steering(1.0, steer)
    est.add_wheel_speed(0.99, omegas)
    est.add_wheel_speed(1.0, omegas)
    return est._axle_sample(1.0, [0.0] * 4)


def test_steered_wheels_slip_nothing_when_they_roll_on_their_heading():
    """5 m/s on a 10 m radius (r = 0.5 rad/s), kinematic steering: the front wheels
    roll 4 % faster than the body. With the steering joints the axle slips are 0;
    without the cos(delta) correction (no steering joints) the front reads +0.04
    of slip that no force made."""
    v, r = 5.0, 0.5
    d_l, d_r = math.atan(r * L / (v - 0.5 * r * TF)), math.atan(r * L / (v + 0.5 * r * TF))
    omegas = _steady_turn(v, r, (d_l, d_r))
    s = _cg_sample({'steering_joints': STEER}, v, r, (d_l, d_r), omegas)
    assert abs(s.slip_f) < 1e-9 and abs(s.slip_r) < 1e-9
    s = _cg_sample({}, v, r, None, omegas)
    assert s.slip_f > 0.03 and abs(s.slip_r) < 1e-9


# ------------------------------------------------------------- lateral gate
# accelerate, coast, then brake through a 3.5 m/s^2 curve, accelerate out straight
FORCE, SECONDS = segments((2, 0), (4, 2500), (2, 0), (6, -1800), (2, 0), (4, 2000))
CURVE = (8.0, 14.0)
CORNERING_DRAG = 150.0      # N along -x from the front tyres' lateral force, not in the torques


#: the steer angle whose front lateral force m a_y (b/L) sin(delta) is that drag at
#: 3.5 m/s^2 (b/L = 0.5 of initial_front_axle_distance)
CURVE_STEER = math.asin(CORNERING_DRAG / (1270.0 * 3.5 * 0.5))


def _gate_run(steer=False, **params):
    """The curve's cornering drag is a force the wheel torques do not contain: the
    car decelerates harder than they say (their force is 150 N too weak a brake:
    2.2 kN of front lateral force at 0.07 rad of steer). ``steer``: the steering
    angle comes with the wheel speeds (steering joints)."""
    est = MassEstimator({'initial_mass': 800.0, **params})
    out = []
    for k, (t, tq, om, vm, a_x, m, q) in enumerate(drive(FORCE, SECONDS, v0=20.0,
                                                         accel_noise=0.15)):
        curve = CURVE[0] <= t < CURVE[1]
        if curve:
            tq = tq + CORNERING_DRAG / 4 * 0.31          # the torques claim the drag's share
            est.add_lateral_accel(t, 3.5)
            est.add_yaw_rate(t, 3.5 / 20.0)
        else:
            est.add_lateral_accel(t, 0.0)
            est.add_yaw_rate(t, 0.0)
        if steer:
            est.add_steering(t, (CURVE_STEER, CURVE_STEER) if curve else (0.0, 0.0))
        est.add_wheel_torque(t, tq)
        est.add_wheel_speed(t, om)
        if vm is not None:
            est.add_velocity(t, vm)
        out.append(est.add_imu(t, a_x))
    return est, out


def test_lateral_gate_keeps_the_cornering_drag_out_of_the_mass():
    """Without the gate (max_lateral_accel = inf) the curve's unmodelled drag
    moves the final mass by several per cent; gated, the curve is skipped
    ('turning', counted in the diagnostics) and the mass holds."""
    est, out = _gate_run()
    err = (out[-1].value - 1270.0) / 1270.0
    assert abs(err) < 0.01
    assert est.skipped['turning'] > 300
    assert float(est.diagnostics()[2]['turning_share']) > 0.1
    est_open, out_open = _gate_run(max_lateral_accel=math.inf)
    assert est_open.skipped['turning'] == 0
    assert abs((out_open[-1].value - 1270.0) / 1270.0) > abs(err) + 0.01


def test_steering_angle_takes_the_cornering_drag_into_the_model():
    """Eq. (15.4): with the steering angle the front tyres' lateral force along
    -x is in the model, so the curve can be used ungated: the final mass holds
    within 0.5 % where without the angle it is more than 1 % off."""
    est, out = _gate_run(steer=True, max_lateral_accel=math.inf)
    assert est.skipped['turning'] == 0
    assert abs((out[-1].value - 1270.0) / 1270.0) < 0.005
    _, out_blind = _gate_run(max_lateral_accel=math.inf)
    assert abs((out_blind[-1].value - 1270.0) / 1270.0) > 0.01


def test_the_cg_load_transfer_loses_the_cornering_drag():
    """The CG's load transfer driver (ground force per unit mass) along the body
    with the steering angle: front forces times cos(delta), less a_y (b/L) sin(delta)."""
    est = CGEstimator({'steering_joints': STEER})
    est.add_mass(0.0, 1270.0)
    est.add_yaw_rate(1.0, 0.175)
    est.add_steering(1.0, (0.06, 0.04))
    forces = [500.0, 500.0, 400.0, 400.0]
    sample = cg_mod.AxleSample(20.0, 0.01, 0.0, 0.0, 1000.0, 800.0, 0.01, 0.01)
    b_over_l = 1.0 - est.estimate / est.cfg.wheelbase
    expected = ((500.0 * math.cos(0.06) + 500.0 * math.cos(0.04) + 800.0) / 1270.0
                - 0.175 * 20.0 * b_over_l * math.sin(0.05)
                - est.cfg.rolling_resistance * est.cfg.gravity)
    assert est._transfer_accel(1.0, sample, forces) == pytest.approx(expected, rel=1e-12)
    plain = CGEstimator()
    plain.add_mass(0.0, 1270.0)
    assert plain._transfer_accel(1.0, sample, forces) == pytest.approx(
        1800.0 / 1270.0 - est.cfg.rolling_resistance * est.cfg.gravity, rel=1e-12)


def test_lateral_gate_ignores_lateral_noise():
    """a_y noise of 0.45 m/s^2 (3 x the simulator's) never trips a 1 m/s^2 gate: it
    is low-passed first."""
    lat = _lateral()
    rng = np.random.default_rng(1)
    tripped = 0
    for k in range(5000):
        lat.add_lateral_accel(k * 0.01, 0.45 * rng.standard_normal())
        tripped += lat.turning(k * 0.01, 20.0)
    assert tripped == 0
    lat.add_yaw_rate(50.0, 0.1)
    assert lat.turning(50.0, 20.0) and not lat.turning(50.0, 5.0)


# ------------------------------------------------------------- pitch path
# the body's pitch follows an outside suspension (test/outside_pitch.py): by
# default a 1.5 Hz pitch mode (damping 0.3) and an anti-dive geometry that halves
# the pitch under braking; the gyro reads its exact rate (REP-103), perfect or biased
def _pitch_error(gyro_bias=0.0, drive=None, **params):
    return outside_pitch.final_error(dict(gyro_bias=gyro_bias, **(drive or {})), **params)


K_OUTSIDE = outside_pitch.static_gain()


def test_gyro_path_on_an_outside_pitch_beats_velocity_and_none_and_ignores_a_bias():
    """On this suspension (1.5 Hz, damping 0.3, anti-dive) the gyro path ends
    -0.03 %, the ground speed's +0.24 %, neither -1.8 % (a bank of the same
    responses fitted one by one and averaged: +0.41 %). A 0.05 deg/s bias moves
    it by under 1e-4: the road pitch-rate state takes it."""
    err, est = _pitch_error(0.0)
    err_b, _ = _pitch_error(math.radians(0.05))
    err_v, _ = _pitch_error(0.0, pitch_source='velocity')
    err_none, _ = _pitch_error(0.0, pitch_source='none')
    assert est.diagnostics()[2]['pitch_source'] == 'gyro'
    assert abs(err) < abs(err_v) and abs(err) < 0.0015
    assert abs(err) < abs(err_none) / 10
    assert abs(err_b - err) < 1e-4


@pytest.mark.parametrize('label', ['3 deg/g: 1.15 Hz, damping 0.27',
                                   '3 deg/g: anti-dive 0.3, anti-squat 0.6',
                                   '1.0 Hz, damping 0.3, anti-dive',
                                   'seed 8, damping 0.5, anti-dive'])
def test_gyro_path_no_worse_than_the_ground_speeds_on_outside_bodies(label):
    """Issue 15: with a perfect gyro the gyro path is no worse than the ground
    speed's, on bodies the estimator does not model (docs/validation.md's table:
    -0.04 / -0.01 / -0.01 / -0.15 % against +0.16 / +0.29 / +0.29 / +0.68 %)."""
    body = dict(outside_pitch.CASES)[label]
    err, _ = outside_pitch.final_error(body)
    err_v, _ = outside_pitch.final_error(body, pitch_source='velocity')
    assert abs(err) <= abs(err_v) and abs(err) < 0.002


@pytest.mark.parametrize('freq, damping', [(1.15, 0.27), (1.8, 0.8)])
def test_gyro_basis_spans_modes_between_its_own(freq, damping, monkeypatch):
    """An underdamped and an overdamped mode off the basis's grid: the static gain
    within 5 % and the mass within 0.1 %. Cut to the lag and one mode (1 Hz,
    damping 0.2), the nearest single shape, the gain is 1.10 x and 0.94 x and
    the mass +0.34 % / -0.04 %: the combination of the responses is what fits."""
    drive = dict(freq=freq, damping=damping, anti_dive=1.0)
    err, est = _pitch_error(drive=drive)
    assert abs(err) < 0.001
    assert est.gyro.static_gain(0)[0] / K_OUTSIDE == pytest.approx(1.0, abs=0.05)
    from reckf_ros.estimators import pitch_modes
    monkeypatch.setattr(pitch_modes, 'PITCH_MODES', ((1.0, 0.2),))
    _, one = _pitch_error(drive=drive)
    assert abs(one.gyro.static_gain(0)[0] / K_OUTSIDE - 1.0) > 0.05


def test_gyro_basis_has_its_own_gain_under_braking():
    """Anti-dive halves the pitch under braking: the braking gain comes out
    0.51 x the driving one (0.505 and 0.987 of the true driving gain), and the
    mass ends within 0.1 %. One gain for both signs, fitted on the same data
    (the bank before), ended +0.41 %."""
    err, est = _pitch_error()
    drive, brake = est.gyro.static_gain(0)[0], est.gyro.static_gain(1)[0]
    assert drive / K_OUTSIDE == pytest.approx(1.0, abs=0.05)
    assert brake / drive == pytest.approx(0.5, abs=0.05)
    assert abs(err) < 0.001
    assert est.diagnostics()[2]['pitch_gains_gyro'].startswith('drive 0.025')


def test_gyro_basis_restart_keeps_what_it_learned():
    """A time restart starts the angle and the responses again and keeps the
    coefficients and their covariance."""
    from reckf_ros.estimators.pitch_modes import GyroPitchBasis
    basis = GyroPitchBasis(0.002, 1e-4, 1e-3, 0.05, 9.81, 0.15)
    for k in range(300):
        basis.step(0.01 * k, -0.01 if 100 <= k < 110 else 0.0, 1.0 if k >= 100 else 0.0)
    coeffs, cov = basis.x[2:].copy(), basis.P[2:, 2:].copy()
    assert basis.body_pitch[0] != 0.0 and basis.static_gain(0)[0] != 0.0
    basis.reset()
    assert basis.psi is None and not basis.p.any() and basis.body_pitch == (0.0, 0.0)
    assert (basis.x[2:] == coeffs).all() and (basis.P[2:, 2:] == cov).all()
    assert not basis.P[0, 2:].any() and basis.P[0, 0] == 1.0


# ------------------------------------------------- the gyro in a rolled turn
def test_yaw_leaking_into_the_gyro_pitch_axis_is_removed():
    """A steady 3.5 m/s^2 left turn at 27 m/s, body rolled 0.055 rad, no pitch: the
    gyro's y reads psi' sin(phi) = 0.007 rad/s (Euler kinematics). The CG's gyro
    angle stays at 0 with Eq. (15.3); without it, it grows to 0.07 rad (4 deg:
    0.7 m/s^2 of false grade) in 10 s."""
    v, r, phi = 27.0, 3.5 / 27.0, 0.055
    est = CGEstimator()
    for k in range(1001):
        t = k * 0.01
        est.add_velocity(t, v)
        est.add_yaw_rate(t, r * math.cos(phi))
        est.add_lateral_accel(t, r * math.cos(phi) * v + 9.81 * math.sin(phi))
        est.add_pitch_rate(t, r * math.sin(phi))
        angle = est._gyro_pitch(t)
    assert abs(angle) < 0.005


def test_the_gyro_bias_is_learned_from_the_ground_speed():
    """A 0.05 deg/s bias on the gyro's pitch axis, 40 s of the outside-pitch drive:
    the kinematic offset against the gyro's angle gives it within 20 % (the
    diagnostics' 'gyro_bias'); with an unbiased gyro it reads under a tenth."""
    bias = math.radians(0.05)
    _, est = _pitch_error(bias)
    assert abs(est.gyro_bias.bias / bias - 1.0) < 0.2
    assert est.diagnostics()[2]['gyro_bias'].endswith('rad/s')
    _, est0 = _pitch_error(0.0)
    assert abs(est0.gyro_bias.bias) < 0.1 * bias


def test_the_gyro_bias_comparison_resumes_after_time_goes_back():
    """A bag replayed in a loop: after its stamps restart the once-a-second
    comparison goes on at once (it waited for the old clock before)."""
    from reckf_ros.estimators.kinematic import GyroBiasObserver
    obs = GyroBiasObserver(9.81)
    for k in range(20):
        obs.step(100.0 + 0.5 * k, 0.01, 0.0, 100.0)
    n = obs.updates
    obs.step(1.0, 0.01, 0.0, 1.0)
    assert obs.updates == n + 1


def test_the_gyro_bias_stddev_carries_the_fits_residuals():
    """The comparison's residuals 5 x its told noise (0.1 against GYRO_BIAS_NOISE
    0.02 m/s^2): without the variance factor the bias's error over 40 runs is RMS
    4.4 of the stated stddevs; with it 0.9."""
    from reckf_ros.estimators.kinematic import GYRO_BIAS_NOISE, GyroBiasObserver
    g, bias = 9.81, 3e-4
    z_plain, z_factor = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        obs = GyroBiasObserver(g)
        for k in range(120):
            t = float(k)
            psi = -bias * t                   # the gyro's angle drifts by its bias
            obs.step(t, 0.05 + 5 * GYRO_BIAS_NOISE * rng.standard_normal(), psi, 0.0)
        err = obs.bias - bias
        z_factor.append(err / obs.stddev)
        z_plain.append(err / math.sqrt(obs.filter.P_floats[1][1]))
    rms = lambda x: math.sqrt(np.mean(np.square(x)))   # noqa: E731
    assert rms(z_plain) > 3.5
    assert 0.6 < rms(z_factor) < 1.5
