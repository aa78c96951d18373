"""The turning drive: two-track model, roll, combined slip, body IMU, steering joints."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from reckf_ros import parameters
from reckf_ros.offline.bag_io import read_messages
from reckf_ros.sim import run, scenarios
from reckf_ros.sim.chassis import Chassis
from reckf_ros.sim.combined import CombinedTyre
from reckf_ros.sim.drive import simulate_drive
from reckf_ros.sim.driver import DrivePlan, Phase
from reckf_ros.sim.imu3d import body_rates, specific_force
from reckf_ros.sim.road import GradeProfile
from reckf_ros.sim.sensors import SensorConfig
from reckf_ros.sim.sensors import GYRO_BIAS_MAX, gyro_bias
from reckf_ros.sim.sensors_turns import sample_turns
from reckf_ros.sim.steering import ackermann, has_steering
from reckf_ros.sim.turn_drive import simulate_turns
from reckf_ros.sim.vehicle import Powertrain, VehicleParams
from reckf_ros.simulate import main

CURVE = DrivePlan(phases=(Phase('cruise', 0.5),
                          Phase('cruise', 3.0, lateral=3.5, steer_ramp=1.0)))
V0 = 20.0


@pytest.fixture(scope='module')
def curve():
    """A 3.5 s steady left-hand curve at 20 m/s, 3.5 m/s^2 (last sample: steady)."""
    return simulate_turns(VehicleParams(), Powertrain(), CURVE, Chassis(), v0=V0,
                          duration=3.4)


@pytest.mark.sim
def test_steady_cornering_gives_ay_equal_v_r(curve):
    k = -1
    assert curve.ay_target[k] == 3.5
    assert abs(curve.ay[k] - curve.v[k] * curve.yaw_rate[k]) < 0.01   # v' ~ 0: a_y = u r
    assert abs(curve.ay[k] - 3.5) < 0.1                                # the driver holds it
    assert curve.yaw_rate[k] > 0.15 and curve.steer[k] > 0            # left turn, left steer
    # roll out of the turn at the 5 deg/g gradient
    assert math.degrees(curve.roll[k]) == pytest.approx(5.0 * curve.ay[k] / 9.81, rel=0.03)


def test_outer_wheels_roll_faster_by_r_track(curve):
    ch, k = Chassis(), -1
    V, r = curve.wheel_ground_speed[k], curve.yaw_rate[k]
    assert V[3] - V[2] == pytest.approx(r * ch.track_width_rear, rel=1e-9)    # rear: exact
    assert V[1] - V[0] == pytest.approx(r * ch.track_width_front, rel=0.05)   # steered front
    # each wheel's angular speed from its own ground speed and slip
    Rk = VehicleParams().kinematic_radius
    w, s = curve.omega[k], curve.slip[k]
    drive = s >= 0
    expect = np.where(drive, V / (1 - s), V * (1 + s)) / Rk
    np.testing.assert_allclose(w, expect, rtol=1e-9)
    assert w[1] > w[0] and w[3] > w[2]


def test_load_moves_outward_axle_sums_conserved(curve):
    p, ch, k = VehicleParams(), Chassis(), -1
    fz, fz0 = curve.fz[k], curve.fz[0]
    assert fz[1] > fz0[1] and fz[3] > fz0[3] and fz[0] < fz0[0] and fz[2] < fz0[2]
    assert fz[:2].sum() == pytest.approx(fz0[:2].sum(), rel=2e-3)
    assert fz[2:].sum() == pytest.approx(fz0[2:].sum(), rel=2e-3)
    assert fz.sum() == pytest.approx(p.mass * p.gravity, rel=1e-9)
    # roll moment about the ground: m a_y h + m g (h - h_rc) phi
    moment = ((fz[1] - fz[0]) * ch.track_width_front + (fz[3] - fz[2]) * ch.track_width_rear) / 2
    e = ch.roll_arm(p.front_axle_distance, p.cg_height, p.wheelbase)
    expect = p.mass * curve.ay[k] * p.cg_height + p.mass * p.gravity * e * curve.roll[k]
    assert moment == pytest.approx(expect, rel=0.01)


@pytest.mark.sim
def test_straight_turning_model_matches_the_drive_model():
    """No steering: the two-track model is the straight drive model."""
    plan = DrivePlan(phases=(Phase('throttle', 0.8, 0.3), Phase('brake', 0.8, 1200.0)))
    p, pt = VehicleParams(), Powertrain()
    a = simulate_turns(p, pt, plan, Chassis(), v0=10.0, duration=1.6)
    b = simulate_drive(p, pt, plan, GradeProfile(), v0=10.0, duration=1.6)
    assert len(a) == len(b)
    np.testing.assert_allclose(a.v, b.v, atol=1e-5)
    np.testing.assert_allclose(a.omega, b.omega, atol=1e-3)
    assert np.abs(a.yaw_rate).max() < 1e-12 and np.abs(a.roll).max() < 1e-12   # round-off


def test_combined_slip_reduces_longitudinal_grip():
    p, ch = VehicleParams(), Chassis()
    tyre = CombinedTyre.of(p, ch)
    fz = np.full(4, 4000.0)
    s = np.full(4, 0.03)
    fx0, fy0 = tyre.forces(s, np.zeros(4), fz)
    np.testing.assert_allclose(fx0[0], p.tyres()[0].force(0.03, 4000.0), rtol=1e-12)
    assert np.all(fy0 == 0)
    for alpha in (0.01, 0.03, 0.08):
        fx, fy = tyre.forces(s, np.full(4, alpha), fz)
        assert np.all(fx < fx0) and np.all(fy > 0)
        assert np.all(fy < tyre.pure_lateral(np.full(4, alpha), fz))   # and vice versa
    # linear at the origin, saturating; inside the friction ellipse everywhere
    fy, = tyre.forces(np.zeros(4), np.full(4, 1e-5), fz)[1:]
    assert fy[0] == pytest.approx(ch.cornering_front * 4000 * 1e-5, rel=1e-6)
    S, A = np.meshgrid(np.linspace(-0.5, 0.5, 41), np.linspace(-0.5, 0.5, 41))
    fx, fy = tyre.forces(S[..., None], A[..., None], fz)
    assert np.all((fx / fz) ** 2 + (fy / fz) ** 2 <= 1 + 1e-9)


def test_ackermann_inner_wheel_steers_more():
    dl, dr = ackermann(np.array([0.05, -0.05]), 1.54, 2.91)
    assert dl[0] > 0.05 > dr[0] > 0 and dr[1] < -0.05 < dl[1] < 0
    # both wheels' normals meet on the rear-axle line: L / tan(d) differ by the track
    assert 2.91 / math.tan(dr[0]) - 2.91 / math.tan(dl[0]) == pytest.approx(1.54)


def test_euler_kinematics_from_the_rotation_matrix():
    """p, q, r = the body rates of R = Rz(psi) Ry(theta) Rx(phi): skew(w) = R^T dR/dt."""
    def rot(psi, th, ph):
        c, s = np.cos, np.sin
        Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
        Ry = np.array([[c(th), 0, s(th)], [0, 1, 0], [-s(th), 0, c(th)]])
        Rx = np.array([[1, 0, 0], [0, c(ph), -s(ph)], [0, s(ph), c(ph)]])
        return Rz @ Ry @ Rx
    ang = np.array([0.3, -0.04, 0.06])            # psi, theta (nose down), phi
    rate = np.array([0.13, 0.02, -0.05])
    h = 1e-6
    R0 = rot(*ang)
    dR = (rot(*(ang + h * rate)) - rot(*(ang - h * rate))) / (2 * h)
    W = R0.T @ dR
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    # body_rates takes the nose-up pitch eps = -theta
    got = body_rates(ang[2], rate[2], -ang[1], -rate[1], rate[0])
    np.testing.assert_allclose(got, w, atol=1e-8)
    # and the accelerometer is the specific force turned into body axes
    f_h = np.array([1.2, 3.5, 9.81])
    fb = R0.T @ rot(ang[0], 0, 0) @ f_h
    np.testing.assert_allclose(specific_force(1.2, 3.5, 9.81, ang[2], -ang[1]), fb, atol=1e-12)


def test_gyro_bias_constant_per_seed(curve):
    b1, b2 = gyro_bias(1), gyro_bias(2)
    np.testing.assert_array_equal(b1, gyro_bias(1))
    assert not np.allclose(b1, b2)
    for s in range(1, 30):
        assert np.all(np.abs(gyro_bias(s)) <= GYRO_BIAS_MAX)
    cfg = SensorConfig(gyro=True)
    sm = sample_turns(curve, cfg, 1, Chassis())
    err = sm['imu']['gyro'] - sm['imu']['gyro_true']
    np.testing.assert_array_equal(sm['imu']['gyro_bias'], b1)
    assert np.all(np.abs(err.mean(axis=0) - b1) < 4 * cfg.gyro_noise / math.sqrt(len(err)))


def test_samples_reproducible_and_imu_in_body_axes(curve):
    cfg = SensorConfig(gyro=True)
    a = sample_turns(curve, cfg, 3, Chassis())
    b = sample_turns(curve, cfg, 3, Chassis())
    c = sample_turns(curve, cfg, 4, Chassis())
    for topic in ('imu', 'wheel_speed', 'wheel_torque', 'velocity'):
        for key, val in a[topic].items():
            if isinstance(val, np.ndarray):
                np.testing.assert_array_equal(val, b[topic][key])
    assert not np.array_equal(a['imu']['ay'], c['imu']['ay'])
    imu, k = a['imu'], a['imu']['k']
    tail = slice(-50, None)
    g = 9.81
    expect = curve.ay[k] + g * np.sin(curve.roll[k])         # f_y ~ a_y + g sin(roll)
    assert abs((imu['ay'] - expect)[tail].mean()) < 0.05
    # in the rolled turn the yaw rate leaks into the pitch axis: q ~ r sin(roll)
    q = imu['gyro_true'][tail, 1]
    np.testing.assert_allclose(q, (curve.yaw_rate[k] * np.sin(curve.roll[k]))[tail], atol=1e-4)
    assert abs(q.mean()) > 0.004
    ws = a['wheel_speed']
    assert ws['position'].shape[1] == 6 and ws['velocity'].shape[1] == 6
    np.testing.assert_allclose(ws['position'][:, 4:], curve.steer_wheels[ws['k']])


def test_only_turns_steers():
    for name in scenarios.names():
        sc = scenarios.get(name)
        assert (sc.plan is not None and has_steering(sc.plan)) == (name == 'turns')


@pytest.mark.sim
def test_simulate_turns_writes_steering_joints_and_imu_fields(tmp_path):
    out = tmp_path / 'turns'
    assert main(['--scenario', 'turns', '--out', str(out), '--duration', '1.0']) == 0
    ch = Chassis()
    n_ws = n_imu = 0
    for topic, _, _, msg in read_messages(out, ['/wheel_speed', '/imu']):
        if topic == '/wheel_speed':
            assert list(msg.name) == parameters.DEFAULT_WHEEL_JOINTS + list(ch.steering_joints)
            assert len(msg.position) == 6 and len(msg.velocity) == 6
            n_ws += 1
        else:
            assert msg.angular_velocity_covariance[0] > 0
            assert msg.linear_acceleration_covariance[0] >= 0
            assert math.isfinite(msg.linear_acceleration.y)
            assert math.isfinite(msg.angular_velocity.z)
            n_imu += 1
    assert n_ws > 90 and n_imu > 90
    truth = yaml.safe_load((out / 'truth.yaml').read_text())
    assert truth['lateral']['steering_joints'] == list(ch.steering_joints)
    assert truth['lateral']['track_width_front'] == ch.track_width_front
    assert len(truth['lateral']['gyro_bias_rad_s']) == 3
    params = (out / 'params.yaml').read_text()
    for name in ('steering_joints', 'track_width_front'):
        assert (name in params) == (name in parameters.defaults())


@pytest.mark.slow
def test_turns_scenario_figures():
    truth, samples = run('turns')
    assert truth.t[-1] >= 100.0
    ay = np.abs(truth.ay)
    assert 3.0 < ay.max() < 4.2
    assert np.degrees(np.abs(truth.roll).max()) < 3.0
    V = truth.wheel_ground_speed
    assert (V.max(axis=1) - V.min(axis=1)).max() > 0.1
    assert np.all(truth.v > 5.0)
