"""MassEstimator and CGEstimator on data that obey their models exactly."""
import math

import numpy as np
import pytest

from reckf_ros.estimators import CGEstimator, MassEstimator
from synthetic import TRUTH, feed

PROTOCOL_M = {'initial_mass': 800.0}
PROTOCOL_CG = {'initial_front_axle_distance': 1.455,
               'tyre_load_sensitivity': 0.0}    # synthetic.py's tyre: Eq. (6)'s


@pytest.mark.parametrize('algorithm', ['reckf', 'ckf'])
def test_mass_converges_from_800_kg(algorithm):
    est = MassEstimator({**PROTOCOL_M, 'algorithm': algorithm})
    last, _ = feed(mass_est=est, seconds=8.0)
    assert abs(last.value - TRUTH['m']) < 0.01 * TRUTH['m']
    # one constant force: the mass is known only up to the offset's physical range
    # (the consider term, Eq. S2), m sigma_c / a = 1270 x 0.05 / 1.4 = 45 kg, and the
    # stddev says so, beside the pitch gain's share (Eq. S7: on one force level the
    # ground speed cannot tell a body's pitch from the offset either)
    expected = TRUTH['m'] * est.params['offset_consider_stddev'] / 1.4
    share = float(est.diagnostics()[2]['pitch_gain_share'])
    assert 0.8 * expected < math.sqrt(last.stddev ** 2 - share ** 2) < 1.2 * expected
    assert est.converged
    assert est.updates > 700


@pytest.mark.parametrize('algorithm', ['reckf', 'ckf'])
def test_cg_converges_from_half_wheelbase(algorithm):
    est = CGEstimator({**PROTOCOL_CG, 'algorithm': algorithm})
    _, last = feed(cg_est=est, seconds=8.0)
    assert abs(last.value - TRUTH['a']) < 0.02
    assert est.rear_axle_distance == pytest.approx(TRUTH['L'] - last.value)


def test_dual_chain_mass_into_cg():
    m, c = MassEstimator(PROTOCOL_M), CGEstimator(PROTOCOL_CG)
    last_m, last_a = feed(mass_est=m, cg_est=c, seconds=8.0)
    assert abs(last_m.value - TRUTH['m']) < 15.0
    assert abs(last_a.value - TRUTH['a']) < 0.03


def test_coasting_is_gated_out():
    # below coast_min_speed (or with it at inf) coasting makes no update
    est = MassEstimator({**PROTOCOL_M, 'coast_min_speed': float('inf')})
    last, _ = feed(mass_est=est, force=0.0, seconds=3.0, v0=20.0)
    assert est.updates == 0
    assert est.skipped['low_excitation'] > 250
    assert last.value == 800.0 and not last.updated
    est = MassEstimator(PROTOCOL_M)
    feed(mass_est=est, force=0.0, seconds=3.0, v0=4.0)
    assert est.updates == 0


def test_cg_none_before_mass_and_bad_mass_refused():
    est = CGEstimator(PROTOCOL_CG)
    assert est.add_imu(0.0, 0.1) is None
    assert not est.add_mass(0.0, 0.0)
    assert not est.add_mass(0.0, -5.0)
    assert not est.add_mass(0.0, math.nan)
    assert est.rejected['mass_invalid'] == 3
    assert est.add_imu(0.01, 0.1) is None
    assert est.add_mass(0.02, 1270.0)
    assert est.add_imu(0.03, 0.1) is not None


def test_stale_inputs_skip_the_update_and_warn():
    est = MassEstimator(PROTOCOL_M)
    feed(mass_est=est, seconds=1.0)
    n = est.updates
    t0 = 1.0
    for k in range(30):   # IMU alone for 0.3 s > max_input_age
        out = est.add_imu(t0 + k * 0.01, 1.3)
    assert est.updates - n <= 10
    assert out.skipped == 'stale_wheel_torque'
    level, _, values = est.diagnostics()
    assert level == 'WARN' and float(values['input_age_s']) > 0.1


def test_time_going_backwards_restarts_time_not_the_estimate():
    est = MassEstimator(PROTOCOL_M)
    last, _ = feed(mass_est=est, seconds=2.0)
    out = est.add_imu(0.0, 1.3)
    assert out.skipped == 'time_restart' and est.time_resets == 1
    assert out.value == pytest.approx(last.value)


def test_non_finite_inputs_are_refused_and_counted():
    est = MassEstimator(PROTOCOL_M)
    assert not est.add_wheel_torque(0.0, [1.0, math.nan, 1.0, 1.0])
    assert not est.add_wheel_speed(0.0, [1.0, 1.0, 1.0])
    assert not est.add_velocity(0.0, math.inf)
    est.add_imu(0.0, math.nan)
    assert sum(est.rejected.values()) == 4
    assert est.estimate == 800.0


def test_set_params_refuses_nonsense_and_keeps_everything():
    est = MassEstimator(PROTOCOL_M)
    feed(mass_est=est, seconds=2.0)
    x, P = est.estimate, est.stddev
    for bad in ({'wheel_radius': -0.3}, {'wheel_radius': 0.0}, {'wheelbase': math.nan},
                {'wheel_inertia': math.inf}, {'algorithm': 'ukf'}, {'no_such': 1.0}):
        with pytest.raises((ValueError, KeyError)):
            est.set_params(bad)
    assert est.estimate == x and est.stddev == P and est.params['wheel_radius'] == 0.31


def test_algorithm_switch_reseeds_from_current_estimate():
    # the filter's own variance compared (the CKF publishes no variance factor)
    est = MassEstimator({**PROTOCOL_M, 'variance_factor_cap': 1.0})
    feed(mass_est=est, seconds=2.0)
    x, sd = est.estimate, est.stddev
    est.set_params({'algorithm': 'ckf'})
    assert est.filter.r is None          # the CKF's posterior (h linear: LinearKF)
    assert est.estimate == x and est.stddev == pytest.approx(sd)
    est.set_params({'algorithm': 'reckf', 'robust_bound': math.inf})
    assert est.filter.r == math.inf and est.estimate == x    # the RECKF's Eq. (27)


def test_tuning_change_reaches_the_filter():
    est = MassEstimator(PROTOCOL_M)
    est.set_params({'accel_noise_stddev': 0.5, 'robust_bound': 80.0})
    assert est.filter.R[0, 0] == pytest.approx(0.25)
    assert est.filter.r * est._m_ref == pytest.approx(80.0)   # r in mu units


def test_reset_returns_to_initial_value():
    est = MassEstimator(PROTOCOL_M)
    feed(mass_est=est, seconds=2.0)
    assert est.estimate != 800.0
    est.reset()
    assert est.estimate == 800.0 and est.updates == 0


def test_cg_refuses_initial_a_outside_wheelbase():
    with pytest.raises(ValueError, match='inside'):
        CGEstimator({'initial_front_axle_distance': 3.5})


def test_diagnostics_keys_of_the_spec():
    for est in (MassEstimator(PROTOCOL_M), CGEstimator(PROTOCOL_CG)):
        _, _, values = est.diagnostics()
        for key in ('estimate', 'stddev', 'updates', 'rejected_inputs', 'converged',
                    'input_age_s'):
            assert key in values


def test_mass_filter_falls_back_to_wheel_speed_for_drag():
    est = MassEstimator(PROTOCOL_M)
    t = 0.0
    for k in range(50):
        t = k * 0.01
        est.add_wheel_torque(t, [200.0] * 4)
        est.add_wheel_speed(t, [30.0 + 0.05 * k] * 4)
        out = est.add_imu(t, 2.0)
    assert est.speed_source == 'wheel_speed' and out.updated
    assert np.isfinite(out.value)


def test_imu_pitch_gradient_removes_the_squat_bias():
    """A body IMU reads a (1 + g k); told k, the mass is unbiased again."""
    import math as _m
    from synthetic import drive
    k = _m.radians(3.0) / 9.81                  # 3 deg/g: a 5 % bias left alone
    results = {}
    for told in (0.0, k):
        est = MassEstimator({**PROTOCOL_M, 'imu_pitch_gradient': told})
        for t, torques, omegas, v, a_x, _ in drive(seconds=8.0, accel_noise=0.05):
            est.add_wheel_torque(t, torques)
            est.add_wheel_speed(t, omegas)
            est.add_velocity(t, v)
            last = est.add_imu(t, a_x * (1.0 + 9.81 * k))
        results[told] = last.value
    assert results[0.0] < 0.97 * TRUTH['m']
    assert abs(results[k] - TRUTH['m']) < 0.01 * TRUTH['m']
