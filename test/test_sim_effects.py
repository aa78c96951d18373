"""Each real-sensor effect: present (measured) when on, absent when off; the
body-IMU physics from first principles; the deceleration variants. Short
runs only (a few seconds of simulation each). No ROS needed."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from reckf_ros.offline.bag_io import read_raw
from reckf_ros.sim import effects as fx
from reckf_ros.sim import run, scenarios
from reckf_ros.sim.body import (PITCH_GRADIENT, Suspension, imu_kinematics,
                                second_order_lag)
from reckf_ros.sim.drive import LoadChange
from reckf_ros.sim.driver import DrivePlan, Phase
from reckf_ros.sim.road import GradeProfile
from reckf_ros.sim.sensors import GYRO_BIAS_MAX, sample
from reckf_ros.sim.vehicle import VehicleParams
from reckf_ros.simulate import main

pytestmark = pytest.mark.sim

DRIVE = scenarios.get('drive')
NOMINAL = VehicleParams()
G = 9.81
SENSOR_EFFECTS = ('pitch', 'settle', 'bias', 'outliers')
VEHICLE_EFFECTS = ('radius', 'stiffness', 'rolling', 'drag')


@pytest.fixture(scope='module')
def head():
    """The drive's first 16 s (cruise, coast, throttle onto the first grade):
    every effect on, and every effect off."""
    return {'on': run(DRIVE, duration=16.0),
            'off': run(DRIVE.with_effects(()), duration=16.0)}


@pytest.fixture(scope='module')
def stop_run():
    """A short stop with the drive's load change: 3 m/s, brake to standstill,
    cargo in 1-3 s after it stands, 7 s standstill, drive off."""
    plan = DrivePlan(phases=(Phase('stop', 5.0, 1300.0, ramp=0.3, hold=7.0),
                             Phase('throttle', 2.0, 0.4)))
    sc = replace(DRIVE, name='stop_test', v0=3.0, duration=30.0, plan=plan,
                 load=LoadChange(delay=1.0, duration=2.0),
                 effects=frozenset({'pitch', 'settle'}))
    truth, samples = run(sc)
    return sc, truth, samples


def _phase_mask(truth, kind):
    ph = np.asarray(truth.phase, dtype=int)
    kinds = [DRIVE.plan.phases[i].kind for i in range(len(DRIVE.plan.phases))]
    return np.array([kinds[i] == kind if i >= 0 else False for i in ph])


# ------------------------------------------------------------------ the switches
@pytest.mark.parametrize('name', VEHICLE_EFFECTS)
def test_each_vehicle_effect_changes_its_own_value_only(name):
    nominal = NOMINAL.__dict__
    alone = fx.true_vehicle(NOMINAL, {name}).__dict__
    others = fx.true_vehicle(NOMINAL, fx.ALL - {name}).__dict__
    allon = fx.true_vehicle(NOMINAL, fx.ALL).__dict__
    changed = {k for k in nominal if alone[k] != nominal[k]}
    assert changed and all(others[k] == nominal[k] for k in changed)      # off: nominal
    assert all(allon[k] == alone[k] for k in changed)
    expect = {'radius': {'rolling_radius'},
              'stiffness': {'slip_stiffness_front', 'slip_stiffness_rear'},
              'rolling': {'rolling_resistance'}, 'drag': {'drag_coefficient'}}[name]
    assert changed == expect
    assert fx.true_vehicle(NOMINAL, {name}).wheel_radius == NOMINAL.wheel_radius  # the lever


def test_sensor_switches_and_names():
    base = DRIVE.sensors
    assert fx.sensors(base, (), gyro=False) == base
    assert fx.sensors(base, {'bias'}, False).imu_bias == 0.05
    assert fx.sensors(base, {'outliers'}, False).outlier_fraction == 0.01
    p = fx.sensors(base, {'pitch'}, False).pitch
    assert p.pitch_gradient == pytest.approx(math.radians(1.5) / G) and not p.settle
    assert fx.sensors(base, {'pitch', 'settle'}, False).pitch.settle
    assert fx.sensors(base, {'bias'}, False).pitch is None
    assert fx.parse('all') == fx.ALL and fx.parse('none') == frozenset()
    assert fx.parse('pitch, bias') == {'pitch', 'bias'}
    with pytest.raises(ValueError, match='unknown effect'):
        fx.parse('pitch,wobble')
    assert DRIVE.effects == fx.ALL
    for name in scenarios.FIXTURES:
        assert scenarios.get(name).effects == frozenset()


# ------------------------------------------------------------------ vehicle effects, measured
def test_rolling_radius_present_on_absent_off(head):
    for case, want in (('on', 0.985), ('off', 1.0)):
        truth, s = head[case]
        ws, vel = s['wheel_speed'], s['velocity']
        coast = _phase_mask(truth, 'coast')[vel['k']] & (truth.t[vel['k']] > 6.5)
        w = np.interp(vel['t_ns'], ws['t_ns'], np.median(ws['velocity'], axis=1))
        ratio = np.median(vel['vx'][coast] / (w[coast] * NOMINAL.wheel_radius))
        assert ratio == pytest.approx(want, abs=0.0015), case      # coast slip ~ -5e-4


def test_slip_stiffness_present_on_absent_off(head):
    for case, want in (('on', 0.8 * 28.0), ('off', 28.0)):
        truth, _ = head[case]
        s, mu = truth.slip, truth.fx / truth.fz
        small = (np.abs(s) < 0.003) & (truth.v[:, None] > 5.0)
        slope = np.sum(mu[small] * s[small]) / np.sum(s[small] ** 2)
        assert slope == pytest.approx(want, rel=0.01), case


def test_rolling_resistance_and_drag_present_on_absent_off(head):
    p = NOMINAL
    for case, f_want, cd_want in (('on', 1.3 * p.rolling_resistance, 1.15 * p.drag_coefficient),
                                  ('off', p.rolling_resistance, p.drag_coefficient)):
        truth, _ = head[case]
        rolling = np.abs(truth.omega) > 5.0
        th = np.tanh(truth.omega / 0.5)
        f = (truth.rolling_force / (truth.fz * th))[rolling]
        assert np.allclose(f, f_want, rtol=1e-12), case
        moving = truth.v > 1.0
        cd = truth.drag[moving] / (0.5 * p.air_density * p.frontal_area * truth.v[moving] ** 2)
        assert np.allclose(cd, cd_want, rtol=1e-12), case
    # and it shows where a user sees it: the coasting deceleration grows
    dec = {c: -np.mean(head[c][0].v_dot[_phase_mask(head[c][0], 'coast')]) for c in head}
    assert dec['on'] - dec['off'] > 0.03


def test_grade_present_on_absent_off(head):
    on, off = head['on'][0], head['off'][0]
    assert np.all(off.theta == 0.0) and np.all(off.kappa == 0.0)
    assert np.tan(on.theta).max() > 0.02                       # climbing the first hill
    assert np.allclose(np.tan(on.theta), DRIVE_ROAD_GRADES(on.x), atol=1e-12)


def DRIVE_ROAD_GRADES(x):
    return scenarios.DRIVE_ROAD.grades(x)


def test_drive_force_balance_with_grade_and_true_parameters(head):
    """Eq. (3) with the true vehicle: sum (T - J dw/dt)/R - drag - f_roll sum F_z tanh
    = m (dv/dt + g sin theta) = m a_x, and sum F_z = m (g cos theta + v^2 kappa)."""
    truth, _ = head['on']
    p = DRIVE.true_vehicle
    lhs = (((truth.torque - p.wheel_inertia * truth.omega_dot) / p.wheel_radius).sum(1)
           - truth.drag - p.rolling_resistance
           * (truth.fz * np.tanh(truth.omega / p.rolling_omega)).sum(1))
    assert np.abs(lhs - truth.mass * truth.specific_force).max() < 1e-6
    W = truth.mass * (G * np.cos(truth.theta) + truth.v ** 2 * truth.kappa)
    assert np.abs(truth.fz.sum(1) - W).max() < 1e-6
    assert np.allclose(truth.specific_force, truth.v_dot + G * np.sin(truth.theta))
    # slip on the kinematic radius: wheel speed = v (1 + s) / R_eff when driving
    drive = truth.slip > 0
    v_ = np.broadcast_to(truth.v[:, None], truth.slip.shape)
    assert np.allclose((truth.omega * p.kinematic_radius)[drive],
                       (v_ / (1.0 - truth.slip))[drive])


# ------------------------------------------------------------------ sensor effects, measured
def _sampled(truth, effects, seed=1):
    return sample(truth, fx.sensors(DRIVE.sensors, effects, gyro=True), seed)


def test_bias_present_on_absent_off(head):
    truth, _ = head['off']
    for effects, want in (({'bias'}, 0.05), ((), 0.0)):
        s = _sampled(truth, effects)
        k = s['imu']['k']
        resid = s['imu']['ax'] - truth.specific_force[k]
        assert np.mean(resid) == pytest.approx(want, abs=0.012)     # sigma / sqrt(1600) = 0.004


def test_gyro_bias_present_on_absent_off(head):
    """Same seed, same noise: the gyro with ``gyro_bias`` is the one without plus the
    run's constant bias on every axis (the turns' draw; `drive` has none by default)."""
    truth, _ = head['off']
    plain, biased = _sampled(truth, ()), _sampled(truth, {'gyro_bias'})
    bias = biased['imu']['gyro_bias']
    assert 'gyro_bias' not in plain['imu'] and 'gyro_bias' not in fx.ALL
    assert np.all(np.abs(bias) <= GYRO_BIAS_MAX) and np.all(bias != 0.0)
    assert np.allclose(biased['imu']['gyro'] - plain['imu']['gyro'], bias, atol=1e-15)
    assert np.array_equal(biased['imu']['ax'], plain['imu']['ax'])


def test_pitch_present_on_absent_off(head):
    """Same seed, so the same noise: the difference of the two IMUs is the pitch."""
    truth, _ = head['off']
    level, body = _sampled(truth, ()), _sampled(truth, {'pitch'})
    k = level['imu']['k']
    d = body['imu']['ax'] - level['imu']['ax']                  # g sin(phi) + a (cos phi - 1)
    sf = truth.specific_force[k] + truth.drag[k] / truth.mass[k]   # sum F_x / m: load transfer
    gain = np.sum(d * sf) / np.sum(sf * sf)
    assert 1.3 < math.degrees(gain / G) * G < 1.6               # 1.5 deg/g, lagged
    phi = body['imu']['pitch']
    assert np.allclose(d, truth.v_dot[k] * (np.cos(phi) - 1) + G * np.sin(phi), atol=1e-12)
    # off: the level IMU, the specific force plus its white noise, nothing else
    resid = level['imu']['ax'] - truth.specific_force[k]
    assert np.std(resid) == pytest.approx(DRIVE.sensors.imu_noise, rel=0.05)
    assert np.all(level['imu']['pitch'] == 0.0)
    # the gyro: pitch rate on top of the road's v kappa (flat here: 0) and noise
    for smp, on in ((body, True), (level, False)):
        extra = np.std(smp['imu']['gyro'][:, 1] + truth.v[k] * truth.kappa[k])
        if on:
            rate = smp['imu']['pitch_rate']
            assert np.abs(rate).max() > DRIVE.sensors.gyro_noise and extra > np.std(
                level['imu']['gyro'][:, 1])
            assert np.allclose(smp['imu']['gyro'][:, 1] - level['imu']['gyro'][:, 1],
                               -smp['imu']['pitch_rate'], atol=1e-12)
        else:
            assert extra == pytest.approx(DRIVE.sensors.gyro_noise, rel=0.1)


def test_gyro_carries_the_road_pitch_rate_without_body_pitch(head):
    truth, _ = head['on']
    s = _sampled(truth, fx.ALL - {'pitch'})
    k = s['imu']['k']
    wy = s['imu']['gyro'][:, 1]
    road = -truth.v[k] * truth.kappa[k]
    assert np.abs(road).max() > 2 * DRIVE.sensors.gyro_noise    # entering the 4 % climb
    assert np.std(wy - road) == pytest.approx(DRIVE.sensors.gyro_noise, rel=0.1)


def test_outliers_present_on_absent_off(head):
    truth, _ = head['off']
    clean = _sampled(truth, ())
    spoilt = _sampled(truth, {'outliers'})
    for topic, key, sigma in (('imu', 'ax', 0.15), ('wheel_torque', 'effort', 1.0),
                              ('wheel_speed', 'velocity', 0.005)):
        d = np.abs(spoilt[topic][key] - clean[topic][key]).reshape(len(clean[topic]['k']), -1)
        hit = np.flatnonzero(d.max(axis=1) > 0)
        assert np.array_equal(hit, spoilt[topic]['outliers'])
        assert 0.005 < len(hit) / len(d) < 0.016, topic         # 1 % of 1600 samples
        assert np.all((d.max(axis=1)[hit] >= 20 * sigma * (1 - 1e-9))
                      & (d.max(axis=1)[hit] <= 100 * sigma * (1 + 1e-9)))
        assert np.all((d > 0).sum(axis=1)[hit] == 1)           # one value per message
        assert 'outliers' not in clean[topic]


def test_settle_present_on_absent_off(stop_run):
    sc, truth, s = stop_run
    (t_in, t_out), = truth.events['standstills']
    l0, l1 = truth.events['load']
    assert t_in < l0 < l1 < t_out
    out = {}
    for effects in ({'pitch', 'settle'}, {'pitch'}):
        smp = _sampled(truth, effects)
        k = smp['imu']['k']
        t = truth.t[k]
        before = (t > t_in + 0.5) & (t < l0)
        after = (t > l1 + 1.0) & (t < t_out)
        out[frozenset(effects)] = (np.degrees(np.mean(smp['imu']['pitch'][after])),
                                   np.degrees(np.mean(smp['imu']['pitch'][before])))
    settled, _ = out[frozenset({'pitch', 'settle'})]
    levelled, before = out[frozenset({'pitch'})]
    k = Suspension().axle_rate(NOMINAL.mass, NOMINAL.cg_height, NOMINAL.wheelbase)
    assert settled == pytest.approx(math.degrees(250 * G / (k * NOMINAL.wheelbase)), abs=0.01)
    assert abs(levelled) < 0.01 and abs(before) < 0.01


def test_load_change_moves_mass_a_h_and_the_static_axle_loads(stop_run):
    sc, truth, _ = stop_run
    lc = sc.load
    m1, a1, h1 = lc.combined(NOMINAL, 1.0)
    assert (m1, a1, h1) == pytest.approx((1520.0, (1270 * 1.015 + 250 * 2.91) / 1520,
                                          (1270 * 0.55 + 250 * 0.8) / 1520))
    (t_in, t_out), = truth.events['standstills']
    k = int(round((t_out - 0.5) / truth.record_dt))
    assert (truth.mass[k], truth.front_axle_distance[k], truth.cg_height[k]) == \
        pytest.approx((m1, a1, h1))
    L = NOMINAL.wheelbase
    front, rear = truth.fz[k, :2].sum(), truth.fz[k, 2:].sum()
    assert front == pytest.approx(m1 * G * (L - a1) / L, rel=1e-4)
    assert rear == pytest.approx(m1 * G * a1 / L, rel=1e-4)
    assert front == pytest.approx(1270 * G * (L - 1.015) / L, rel=1e-4)    # cargo over the rear axle
    assert abs(truth.v[k]) < 1e-3 and np.abs(truth.omega[k]).max() < 1e-2


# ------------------------------------------------------------------ body IMU from first principles
def test_imu_kinematics_is_the_rotated_specific_force():
    rng = np.random.default_rng(0)
    n = 200
    v, vd = rng.uniform(0, 30, n), rng.uniform(-8, 4, n)
    th, ka = rng.uniform(-0.1, 0.1, n), rng.uniform(-2e-3, 2e-3, n)
    phi, phid = rng.uniform(-0.05, 0.05, n), rng.uniform(-0.2, 0.2, n)
    fx_, fz_, wy = imu_kinematics(v, vd, th, ka, phi, phid, G)
    for i in range(n):
        t_hat = np.array([math.cos(th[i]), math.sin(th[i])])      # along the road (x, z world)
        n_hat = np.array([-math.sin(th[i]), math.cos(th[i])])     # road normal
        acc = vd[i] * t_hat + v[i] ** 2 * ka[i] * n_hat
        f = acc - np.array([0.0, -G])                             # specific force
        b = th[i] + phi[i]                                        # body pitch from horizontal
        xb, zb = np.array([math.cos(b), math.sin(b)]), np.array([-math.sin(b), math.cos(b)])
        assert fx_[i] == pytest.approx(f @ xb, abs=1e-12)
        assert fz_[i] == pytest.approx(f @ zb, abs=1e-12)
        assert fx_[i] == pytest.approx(vd[i] * math.cos(phi[i]) + v[i] ** 2 * ka[i]
                                       * math.sin(phi[i]) + G * math.sin(b), abs=1e-12)
    assert np.allclose(wy, -(v * ka + phid))       # REP-103: +y left, nose-down positive


def test_suspension_is_a_second_order_lag_with_the_pitch_gradient():
    dt, f, z = 1e-3, 1.5, 0.5
    u = np.r_[np.zeros(100), np.ones(4000)]
    phi, rate = second_order_lag(u, dt, f, z)
    assert phi[-1] == pytest.approx(1.0, abs=1e-6)
    overshoot = phi.max() - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * z / math.sqrt(1 - z * z)), abs=2e-3)
    t_peak = (np.argmax(phi) - 100) * dt
    assert t_peak == pytest.approx(1 / (2 * f * math.sqrt(1 - z * z)), abs=2e-3)
    assert np.allclose(np.gradient(phi, dt)[200:-5], rate[200:-5], atol=2e-3)
    # the spring rate reproduces 1.5 deg/g under the steady load transfer m h a / L
    s = Suspension()
    k = s.axle_rate(NOMINAL.mass, NOMINAL.cg_height, NOMINAL.wheelbase)
    dF = NOMINAL.mass * NOMINAL.cg_height * G / NOMINAL.wheelbase        # 1 g
    assert math.degrees(2 * dF / (k * NOMINAL.wheelbase)) == pytest.approx(1.5)
    assert PITCH_GRADIENT == pytest.approx(math.radians(1.5) / G)


def test_grade_profile_is_smooth_and_kappa_its_derivative():
    road = scenarios.DRIVE_ROAD
    s = np.linspace(-10, 2100, 20001)
    th = np.array([road.theta_kappa(x)[0] for x in s])
    ka = np.array([road.theta_kappa(x)[1] for x in s])
    assert np.allclose(np.gradient(th, s)[1:-1], ka[1:-1], atol=2e-6)
    assert np.abs(np.diff(th)).max() < 1e-4                       # continuous
    g = road.grades(s)
    assert g.min() == pytest.approx(-0.06) and g.max() == pytest.approx(0.06)
    assert road.max_curvature() < 1e-3                            # sag/crest radius > 1 km
    with pytest.raises(ValueError):
        GradeProfile(knots=((0.0, 0.0), (0.0, 0.01)))


# ------------------------------------------------------------------ deceleration variants
@pytest.fixture(scope='module')
def decel_bags(sim_bag):
    """The deceleration scenario and its variants, from the simulated-bag cache."""
    out = {}
    for name, args in (('deceleration', []), ('deceleration_bias', []),
                       ('deceleration_pitch', []), ('with_pitch', ['--with', 'pitch'])):
        scen = 'deceleration' if name == 'with_pitch' else name
        out[name] = {}
        for topic, _, t, raw in read_raw(sim_bag(scen, *args)):
            out[name].setdefault(topic, []).append((t, raw))
    return out


def _ax(rows):
    from reckf_ros.offline.bag_io import typestore
    ts = typestore()
    return np.array([ts.deserialize_cdr(r, 'sensor_msgs/msg/Imu').linear_acceleration.x
                     for _, r in rows])


def test_deceleration_variants_differ_from_the_fixture_by_their_effect_only(decel_bags):
    base = decel_bags['deceleration']
    for name in ('deceleration_bias', 'deceleration_pitch', 'with_pitch'):
        for topic in ('/wheel_torque', '/wheel_speed', '/velocity', '/ground_truth/mass'):
            assert decel_bags[name][topic] == base[topic], (name, topic)
    assert np.allclose(_ax(decel_bags['deceleration_bias']['/imu']) - _ax(base['/imu']), 0.05,
                       atol=1e-12)
    d = _ax(decel_bags['deceleration_pitch']['/imu']) - _ax(base['/imu'])
    braking = slice(250, 500)                                    # t = 2.5 .. 5 s, ~ -4.1 m/s^2
    dive = np.median(d[braking])                                 # g sin(phi), phi ~ K a
    assert dive == pytest.approx(G * math.sin(PITCH_GRADIENT * -4.15), rel=0.1)
    assert decel_bags['with_pitch']['/imu'] == decel_bags['deceleration_pitch']['/imu']


def test_grade_effect_needs_the_drive_and_unknown_effects_are_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(['--scenario', 'acceleration', '--out', str(tmp_path / 'x'), '--with', 'grade'])
    assert err.value.code == 2 and 'road profile' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(['--scenario', 'drive', '--out', str(tmp_path / 'y'), '--without', 'wobble'])
    assert 'unknown effect' in capsys.readouterr().err
    assert main(['--list-effects']) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in fx.EFFECTS)
    assert main(['--scenario', 'drive', '--out', str(tmp_path / 'z'), '--duration', '0.5',
                 '--effects', 'none']) == 0
    import yaml
    truth = yaml.safe_load((tmp_path / 'z' / 'truth.yaml').read_text())
    assert truth['effects'] == [] and truth['command'].endswith('--effects none')
