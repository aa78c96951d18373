"""Standstill release: a load change at a stop is found within seconds of driving off."""
import math

import numpy as np
import pytest

from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.signals import StandstillDetector
from mass_drive import drive, run
from synthetic import segments

# accelerate, brake to a stop, stand (load +250 kg at t = 20 s), drive off at 27 s
FORCE, SECONDS = segments((1, 0), (8, 2500), (6, -2500), (12, -500), (10, 2500), (10, 1500))
T_LOAD, T_DRIVE_OFF = 20.0, 27.0


def _mass(t):
    return 1270.0 if t < T_LOAD else 1520.0


def _run(**params):
    est = MassEstimator({'initial_mass': 800.0, **params})
    t, m, truth = run(est, drive(FORCE, SECONDS, mass=_mass))
    return est, t, m, truth


def test_new_mass_found_within_10_s_of_driving_off():
    est, t, m, truth = _run()
    after = (t >= T_DRIVE_OFF + 10.0)
    assert np.all(np.abs(m[after] - truth[after]) < 0.02 * truth[after])
    assert est.standstill_releases == 1
    _, _, values = est.diagnostics()
    assert values['standstill_releases'] == '1'


def test_without_the_release_the_old_mass_sticks():
    # the same drive with the release disabled: the test above would fail
    _, t, m, truth = _run(standstill_min_duration=math.inf)
    i = np.searchsorted(t, T_DRIVE_OFF + 10.0)
    assert abs(m[i] - truth[i]) > 0.05 * truth[i]


def test_no_update_while_standing():
    est, t, m, _ = _run()
    standing = (t > 19.2) & (t < T_DRIVE_OFF - 0.1)
    assert np.ptp(m[standing]) == 0.0
    assert est.skipped['standstill'] > 500


def test_short_stop_does_not_release():
    est, *_ = _run(standstill_min_duration=30.0)
    assert est.standstill_releases == 0


def test_release_raises_variance_to_initial_and_keeps_estimate():
    # the filter's variance alone (no consider term): the release sets it
    est, *_ = _run(standstill_min_duration=math.inf, offset_consider_stddev=0.0,
                   pitch_source='none')
    x, sd = est.estimate, est.stddev
    assert sd < 50.0
    est._release_after_standstill()
    assert est.estimate == x
    assert est.stddev == pytest.approx(est.params['initial_mass_stddev'])


def test_cg_estimator_shares_the_release():
    est = CGEstimator()
    est.filter.P = np.array([[1e-4]])
    est._release_after_standstill()
    assert est.stddev == pytest.approx(est.params['initial_front_axle_distance_stddev'])


def test_detector_counts_one_standstill_of_minimum_length():
    d = StandstillDetector(0.1, 2.0)
    events = [d.update(0.1 * k, 0.0 if 10 <= k < 40 else 5.0) for k in range(60)]
    assert events.count(True) == 1 and events.index(True) == 40
    d.reset()
    events = [d.update(0.1 * k, 0.0 if 10 <= k < 25 else 5.0) for k in range(60)]
    assert not any(events)                 # 1.5 s < 2 s


def test_standstill_from_wheel_speed_without_ground_speed():
    est = MassEstimator()
    for k in range(400):
        t = 0.01 * k
        est.add_wheel_torque(t, [0.0] * 4)
        est.add_wheel_speed(t, [0.0] * 4 if k < 300 else [10.0] * 4)
        est.add_imu(t, 0.0)
    assert est.standstill_releases == 1


def _stop_then_drive_off(est, imu):
    """13 s at 100 Hz: standing until 10 s, then driving off; ``imu(t)`` gives the
    IMU sample (a_x, pitch rate or None) at t."""
    for k in range(1300):
        t = k * 0.01
        v = 1.0 + 0.5 * (t - 10.0) if t >= 10.0 else 0.0
        est.add_wheel_torque(t, [60.0] * 4 if t >= 10.0 else [0.0] * 4)
        est.add_wheel_speed(t, [v / 0.31] * 4)
        est.add_velocity(t, v)
        a_x, rate = imu(t)
        if rate is not None:
            est.add_pitch_rate(t, rate)
        est.add_imu(t, a_x)
    return est


def _tilted_stop(t_load, **params):
    """A stop whose load tilts the body at ``t_load`` (the accelerometer +0.1 m/s^2,
    noise 0.1 as told). Returns the offset shift read at the stop."""
    rng = np.random.default_rng(3)
    est = _stop_then_drive_off(
        MassEstimator({'initial_mass': 1270.0, **params}),
        lambda t: (0.05 + (0.1 if t >= t_load else 0.0) + 0.1 * rng.standard_normal(), None))
    return est.attitude_shift


def test_a_load_soon_after_stopping_ends_the_first_window():
    """Loaded 2.5 s after stopping, inside the first window (1-4 s): the change
    ends that window, and the shift is read as 0.089 m/s^2 for the true 0.1 (the
    same as a load at 6 s); with the window fixed (threshold inf) it took 1.5 s of
    the new attitude and read 0.039."""
    assert _tilted_stop(2.5) == pytest.approx(0.1, abs=0.02)
    assert _tilted_stop(2.5, standstill_change_threshold=math.inf) < 0.06


def test_a_load_just_before_driving_off_is_read_after_it():
    """Loaded 1.2 s before driving off, inside the late window (6.5-9.5 s): the
    window is read after the change (and CHANGE_SPAN, standstill_attitude.py, for
    the body to settle):
    0.125 m/s^2 for the true 0.1 from its last 0.2 s; fixed, it read 0.012."""
    assert _tilted_stop(8.8) == pytest.approx(0.1, abs=0.05)
    assert _tilted_stop(8.8, standstill_change_threshold=math.inf) < 0.03
    assert _tilted_stop(7.5) == pytest.approx(0.1, abs=0.02)


def test_without_a_change_the_windows_are_whole():
    """No load, or one between the two windows: neither check moves a window (the
    shift equals the fixed windows')."""
    for t_load in (20.0, 6.0):
        assert _tilted_stop(t_load) == _tilted_stop(t_load, standstill_change_threshold=math.inf)


def _gyro_stop(seed, gyro=True, bias=5e-4, ramp=(4.0, 6.0)):
    """A 10 s stop whose body tilts nose-up by 0.1/g rad (ramped over 4-6 s, between
    the windows), the accelerometer 0.15 m/s^2 noisy, the gyro (REP-103: -dphi/dt)
    0.002 rad/s noisy with a bias; then driving off. Returns the shift's error."""
    g = 9.81
    rng = np.random.default_rng(seed)
    t0, t1 = ramp
    phi = lambda t: 0.1 / g * min(max((t - t0) / (t1 - t0), 0.0), 1.0)   # noqa: E731

    def imu(t):
        rate = None
        if gyro:
            rate = (-(phi(t + 0.005) - phi(t - 0.005)) / 0.01 + bias
                    + 0.002 * rng.standard_normal())
        return 0.05 + g * math.sin(phi(t)) + 0.15 * rng.standard_normal(), rate
    est = _stop_then_drive_off(MassEstimator({'initial_mass': 1270.0}), imu)
    return est.attitude_shift - g * math.sin(0.1 / g), est.attitude.measured


def test_the_gyro_halves_the_stop_shifts_error():
    """Eq. S10: the tilt also read from the integrated pitch rate, its bias (5e-4
    rad/s, 0.027 m/s^2 over the 5.5 s between the windows were it left in) from the
    late window, weighed with the accelerometer's by their variances from the
XX
    accelerometer's alone, and each reading's stated sigma is about its error's."""
    with_gyro, accel_only, gyro_only = [], [], []
    for seed in range(12):
        err, (s_a, sd_a, s_g, sd_g) = _gyro_stop(seed)
        with_gyro.append(err)
        accel_only.append(_gyro_stop(seed, gyro=False)[0])
        gyro_only.append((s_g - 0.1) / sd_g)
        assert sd_a == pytest.approx(0.15 * math.sqrt(1 / 300 + 1 / 300), rel=0.15)
    rms = lambda x: math.sqrt(np.mean(np.square(x)))   # noqa: E731
    assert rms(with_gyro) < 0.6 * rms(accel_only), (rms(with_gyro), rms(accel_only))
    assert 0.5 < rms(gyro_only) < 1.6


def test_a_slow_load_ramp_into_the_first_window_leaves_the_gyros_bias_alone():
    """The tilt ramped over 3.5-6 s: its first 0.5 s lies in the first window, too
    slow for the accelerometer's check there. The body's rate then is not the
    gyro's bias: read from the late window only, the gyro's shift stays within its
    stated sigma (RMS z 0.7 over 12 stops; with the bias pooled over both windows,
    as first tried, 2.5, and the drive's seeds 2, 3 and 5 were 0.02 m/s^2 low)."""
    z = []
    for seed in range(12):
        _, (_s_a, _sd_a, s_g, sd_g) = _gyro_stop(seed, ramp=(3.5, 6.0))
        z.append((s_g - 0.1) / sd_g)
    assert math.sqrt(np.mean(np.square(z))) < 1.5, z
