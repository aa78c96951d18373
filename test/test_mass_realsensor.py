"""Body pitch, accelerometer bias and a load that tilts the body, handled without
being told, on short synthetic drives (test/mass_drive.py); each test also runs
the estimator with that handling switched off and shows the error it removes."""
import math

import numpy as np
import pytest

from reckf_ros.estimators import MassEstimator
from mass_drive import drive, run
from synthetic import segments

# coast, then driving at several levels with coasts between: changes of
# excitation, mostly of one sign (balanced +/- forces would hide an offset
# from the mass even without the offset state)
FORCE, SECONDS = segments((2, 0), (4, 2500), (3, 0), (4, 800), (3, 1800), (3, 0), (4, 1200),
                          (4, 2200))
PITCH = math.radians(1.5) / 9.81            # 1.5 deg/g
OFF = {'offset_stddev': 1e-4, 'offset_process_noise': 0.0}      # d pinned at 0
NO_PITCH = {'pitch_gain_stddev': 0.0}                            # kappa pinned at 0


def _final_error(params, gyro=False, **effects):
    est = MassEstimator({'initial_mass': 800.0, **params})
    _, m, truth = run(est, drive(FORCE, SECONDS, v0=20.0, accel_noise=0.15, **effects),
                      gyro=gyro)
    return (m[-1] - truth[-1]) / truth[-1], est


def test_accelerometer_bias_is_taken_by_the_offset():
    """The mass the bias costs (against the same drive without it): ~0 with the
    offset state, 2 % with d pinned at 0."""
    err, est = _final_error({}, bias=0.05)
    assert abs(err) < 0.01
    assert abs(err - _final_error({})[0]) < 0.003
    assert est.offset == pytest.approx(0.05, abs=0.02)
    assert _final_error(OFF, bias=0.05)[0] - _final_error(OFF)[0] < -0.015


@pytest.mark.parametrize('gyro', [True, False], ids=['gyro', 'ground_speed'])
def test_body_pitch_gain_found_from_gyro_or_ground_speed(gyro):
    err, est = _final_error({}, gyro=gyro, pitch=PITCH)
    assert abs(err) < 0.01
    assert est.pitch_gain == pytest.approx(9.81 * PITCH, abs=0.012)
    err_off, _ = _final_error(NO_PITCH, gyro=gyro, pitch=PITCH)
    assert err_off < -0.015                 # m (1 - g k): the squat and dive bias


def test_pitch_on_a_changing_grade_with_the_gyro():
    grade = lambda x: 0.05 * math.sin(x / 150.0)                  # noqa: E731
    err, _ = _final_error({}, gyro=True, pitch=PITCH, grade=grade)
    assert abs(err) < 0.01


def test_no_pitch_no_bias_costs_little():
    err, est = _final_error({})
    assert abs(err) < 0.01


# a load that tilts the body at a stop: +250 kg and 0.6 deg nose-up at t = 14..15 s
STOP_FORCE, STOP_SECONDS = segments((1, 0), (5, 2500), (5, -2500), (9, -300), (10, 3000),
                                    (4, -1500), (5, 1500))


def _stop_run(**params):
    est = MassEstimator({'initial_mass': 800.0, **params})
    t, m, truth = run(est, drive(STOP_FORCE, STOP_SECONDS, mass=lambda t: 1270.0 if t < 14 else 1520.0,
                                 settle=lambda t: math.radians(0.6) if t >= 15 else 0.0,
                                 accel_noise=0.15, pitch=PITCH), gyro=True)
    return est, t, m, truth


def test_offset_moved_by_what_the_accelerometer_saw_at_the_stop():
    est, t, m, truth = _stop_run()
    assert est.attitude_shift == pytest.approx(9.81 * math.radians(0.6), abs=0.035)  # 3 sigma
    w = (t > 28.0) & (t < 30.0)              # the constant acceleration after driving off
    assert np.abs(m[w] - truth[w]).max() < 0.02 * 1520.0
    # without it (window longer than the stop) the mass drifts off
    _, t, m, truth = _stop_run(standstill_offset_window=30.0)
    w = (t > 28.0) & (t < 30.0)
    assert np.abs(m[w] - truth[w]).max() > 0.04 * 1520.0


# the pitch follows the ground force (load transfer h F / L on fixed springs):
# +250 kg at a stop leaves the pitch per newton as it was. 81 s of changing
# excitation, stop at 82 s, load at 92 s, drive off at 97 s into 12 s of 3 kN
LOAD_PRE = [(2, 0), (4, 2500), (3, 0), (4, -1500), (3, 1800), (3, -800), (4, 1200),
            (4, -1800)] * 3
LOAD_FORCE, LOAD_SECONDS = segments(*LOAD_PRE, (6, -2500), (10, -300), (12, 3000))
T_LOAD, T_OFF = 92.0, 97.0


def test_pitch_gain_kept_through_a_load_change():
    """Cargo does not soften the springs: after the stop the pitch regressor,
    ground force / m_ref, still carries the gain learned before. With the
    force per *estimated* mass (the regressor before) the gyro's gain ends
    62 % high (0.042 for 0.026: it fits one k to a pitch per newton that
    seems to grow with the load) and the mass after driving off sits 1.84 %
    low (here 1.49 %)."""
    est = MassEstimator({'initial_mass': 800.0})
    t, m, truth = run(est, drive(LOAD_FORCE, LOAD_SECONDS,
                                 mass=lambda t: 1270.0 if t < T_LOAD else 1520.0,
                                 accel_noise=0.15, pitch=PITCH), gyro=True)
    assert est.standstill_releases == 2          # the start, and the stop
    assert est.pitch_gain == pytest.approx(9.81 * PITCH, rel=0.1)
    w = t > T_OFF + 3.0
    assert np.abs(m[w] - truth[w]).max() < 0.017 * 1520.0


def test_pitch_force_is_per_reference_mass_not_per_estimate():
    est = MassEstimator({'initial_mass': 800.0})
    g, fr = est.params['gravity'], est.params['rolling_resistance']
    a = est.pitch_force(3000.0)
    assert a == pytest.approx((3000.0 - est.estimate * g * fr) / 800.0)
    est.filter.x = np.array([0.5, 0.0])        # the estimate doubles to 1600 kg
    assert est.pitch_force(3000.0) == pytest.approx(a - 800.0 * g * fr / 800.0)
