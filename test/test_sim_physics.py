"""Physics of the straight-line EV simulator (reckf_ros.sim): no ROS needed."""
from __future__ import annotations

import math

import numpy as np
import pytest

from reckf_ros import parameters
from reckf_ros.sim import run, scenarios
from reckf_ros.sim.tyre import Pacejka, slip, slip_partials
from reckf_ros.sim.vehicle import (Manoeuvre, Model, Powertrain, VehicleParams,
                                   simulate)

pytestmark = pytest.mark.sim

VEH = VehicleParams()
PT = Powertrain()


# ------------------------------------------------------------------ shared runs
@pytest.fixture(scope='module')
def acc():
    """First 3 s of the acceleration scenario (stiff 1 km/h start, pedal ramp)."""
    truth, _ = run('acceleration', duration=3.0)
    return truth


@pytest.fixture(scope='module')
def dec():
    """The whole deceleration scenario (coast, brake onset, braking)."""
    truth, _ = run('deceleration')
    return truth


@pytest.fixture(scope='module')
def grade_run():
    truth, _ = run('grade', duration=3.0)
    return truth


def _mg(truth):
    return truth.vehicle.mass * truth.vehicle.gravity


# ------------------------------------------------------------------ parameters
def test_vehicle_defaults_equal_the_parameter_table():
    d = parameters.defaults()
    for key, value in VEH.estimator_params().items():
        if key != 'tyre_load_sensitivity':
            assert value == d[key], key
    # the paper's vehicle has Eq. (6)'s tyre; the table's default is a real tyre's
    assert (VEH.tyre_load_sensitivity, d['tyre_load_sensitivity']) == (0.0, 0.2)
    assert (VEH.mass, VEH.front_axle_distance) == (1270.0, 1.015)
    assert VEH.rear_axle_distance == pytest.approx(1.895)
    assert VEH.frontal_area == 2.2 and VEH.slip_stiffness_front == 28.0


# ------------------------------------------------------------------ tyre
def test_pacejka_slope_at_zero_is_the_configured_stiffness():
    for cx in (28.0, 20.0, 35.0):
        tyre = Pacejka(cx)
        h = 1e-7
        slope = (tyre.mu(h) - tyre.mu(-h)) / (2 * h)
        assert slope == pytest.approx(cx, rel=1e-6)
        assert tyre.dmu_ds(0.0) == pytest.approx(cx, rel=1e-12)
        assert tyre.mu(0.0) == 0.0
    t = Pacejka(28.0)
    assert 0.07 < t.peak_slip() < 0.09            # B s = tan(pi / 3.3)
    assert t.mu(t.peak_slip()) == pytest.approx(1.0)   # D = mu = 1
    s = np.linspace(-0.05, 0.05, 11)
    assert np.allclose(t.inverse(t.mu(s)), s, atol=1e-12)
    # a slip offset shifts the zero-force point
    assert Pacejka(28.0, slip_offset=0.002).mu(0.002) == 0.0


def test_slip_definition_and_its_partials():
    R = 0.31
    assert slip(10.0, 3.1, R) == 0.0
    assert slip(20.0, 5.0, R) == pytest.approx(1 - 5.0 / 6.2)      # drive
    assert slip(10.0, 5.0, R) == pytest.approx(3.1 / 5.0 - 1)      # brake
    assert slip(0.0, 0.0, R) == 0.0                                # standstill guard
    assert abs(slip(0.1, 0.0, R)) <= 0.031 / 0.1 + 1e-12
    rng = np.random.default_rng(0)
    for _ in range(50):
        v = rng.uniform(0.2, 30.0)
        w = v / R * (1 + rng.uniform(-0.1, 0.1))
        s, dw, dv = slip_partials(np.array([w]), v, R)
        h = 1e-6
        assert dw[0] == pytest.approx(
            (slip(w + h, v, R) - slip(w - h, v, R)) / (2 * h), rel=1e-5)
        assert dv[0] == pytest.approx(
            (slip(w, v + h, R) - slip(w, v - h, R)) / (2 * h), rel=1e-5)


def test_model_inlined_tyre_and_jacobian_match_the_reference():
    model = Model(VEH, PT, Manoeuvre(throttle=0.4, brake_torque=800.0), grade=0.03)
    y = np.array([12.0, 39.0, 38.5, 39.4, 38.2, 150.0])
    dy, out, jac = model.evaluate(0.5, y, jacobian=True)
    tf, tr = VEH.tyres()
    s = slip(y[1:5], y[0], VEH.wheel_radius)
    assert np.allclose(out['s'], s)
    ref_mu = np.array([tf.mu(s[0]), tf.mu(s[1]), tr.mu(s[2]), tr.mu(s[3])])
    assert np.allclose(out['fx'], out['fz'] * ref_mu)
    num = np.empty((6, 6))
    for j in range(6):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        num[:, j] = (model.evaluate(0.5, yp)[0] - model.evaluate(0.5, ym)[0]) / (2 * h)
    assert np.allclose(jac, num, rtol=1e-4, atol=1e-6 * np.abs(num).max())


# ------------------------------------------------------------------ loads
def test_axle_loads_at_rest():
    m, g, L = VEH.mass, VEH.gravity, VEH.wheelbase
    a, b = VEH.front_axle_distance, VEH.rear_axle_distance
    assert VEH.static_axle_loads() == pytest.approx((m * g * b / L, m * g * a / L))
    truth = simulate(VEH, PT, Manoeuvre(), v0=0.0, duration=0.5)
    fz = truth.fz
    assert np.allclose(fz[:, :2].sum(1), m * g * b / L, rtol=1e-9)
    assert np.allclose(fz[:, 2:].sum(1), m * g * a / L, rtol=1e-9)
    assert np.allclose(fz[:, 0], fz[:, 1]) and np.allclose(fz[:, 2], fz[:, 3])
    assert np.all(truth.v == 0.0) and np.all(truth.omega == 0.0)
    assert np.all(truth.fx == 0.0)


def test_load_transfer_sign_and_size(acc, dec):
    m, g, a, L, h = VEH.mass, VEH.gravity, VEH.front_axle_distance, VEH.wheelbase, VEH.cg_height
    k = int(round(2.5 / acc.record_dt))             # settled (tau = 0.05 s)
    rear = acc.fz[k, 2:].sum()
    assert rear > m * g * a / L + 300.0             # acceleration: load moves to the rear
    assert rear == pytest.approx((m * g * a + h * acc.fx[k].sum()) / L, rel=1e-4)
    assert acc.fz[k].sum() == pytest.approx(m * g)
    k = int(round(3.0 / dec.record_dt))
    front = dec.fz[k, :2].sum()
    assert front > m * g * VEH.rear_axle_distance / L + 800.0   # braking: to the front
    assert dec.fz[k, 2:].sum() == pytest.approx((m * g * a + h * dec.fx[k].sum()) / L, rel=1e-4)


# ------------------------------------------------------------------ rolling
def test_zero_torque_without_losses_rolls_without_slip():
    lossless = VEH.with_(rolling_resistance=0.0, drag_coefficient=0.0)
    truth = simulate(lossless, PT, Manoeuvre(), v0=20.0, duration=2.0)
    R = VEH.wheel_radius
    assert np.allclose(truth.omega * R, truth.v[:, None], rtol=1e-12, atol=1e-12)
    assert np.allclose(truth.v, 20.0, rtol=1e-12)
    assert np.all(np.abs(truth.slip) < 1e-12)


def test_coasting_wheels_roll_at_vehicle_speed():
    truth = simulate(VEH, PT, Manoeuvre(), v0=20.0, duration=2.0)
    wr = truth.omega * VEH.wheel_radius
    rel = np.abs(wr - truth.v[:, None]) / truth.v[:, None]
    assert rel.max() < 1e-3          # only the rolling-resistance slip, ~f_roll / C_x
    assert np.all(truth.slip < 0)
    assert truth.v[-1] < truth.v[0]


# ------------------------------------------------------------------ Eq. (3) identity
def _eq3_residual(truth, omega_dot, accel):
    v = truth.vehicle
    m, R, J = v.mass, v.wheel_radius, v.wheel_inertia
    rhs = ((truth.torque - J * omega_dot).sum(1) / R - truth.drag
           - truth.rolling_force.sum(1))
    return m * accel - rhs


@pytest.mark.parametrize('which', ['acc', 'dec', 'grade_run'])
def test_eq3_identity_in_recorded_truth(which, request):
    truth = request.getfixturevalue(which)
    # the model's own derivatives: exact
    res = _eq3_residual(truth, truth.omega_dot, truth.specific_force)
    assert np.abs(res).max() < 1e-6 * _mg(truth)
    # rolling = f_roll * sum F_z away from standstill, and sum F_z = m g cos(theta)
    fz = truth.fz.sum(1)
    assert np.allclose(fz, _mg(truth) * math.cos(math.atan(truth.grade)))
    rolling = truth.omega.min(1) > 3.0          # tanh(w / 0.5 rad/s) = 1 there
    assert rolling.sum() > 1000
    assert np.allclose(truth.rolling_force.sum(1)[rolling],
                       truth.vehicle.rolling_resistance * fz[rolling], rtol=1e-4)
    # finite differences of the recorded states: integration error only
    dt = truth.record_dt
    wd = (truth.omega[2:] - truth.omega[:-2]) / (2 * dt)
    vd = (truth.v[2:] - truth.v[:-2]) / (2 * dt)
    g_sin = truth.vehicle.gravity * math.sin(math.atan(truth.grade))
    sub = type(truth)(truth.vehicle, truth.grade, truth.record_dt, truth.dt,
                      {k: val[1:-1] for k, val in truth.data.items()})
    res = _eq3_residual(sub, wd, vd + g_sin)
    skip = int(0.35 / dt)  # the first pedal ramp and wheel spin-up are steep
    assert np.percentile(np.abs(res[skip:]), 99) < 2.0            # N, of ~2000-5000 N
    assert np.abs(res).max() < 0.02 * _mg(truth)


# ------------------------------------------------------------------ balances
@pytest.mark.parametrize('which', ['acc', 'dec', 'grade_run'])
def test_energy_and_momentum_balance(which, request):
    tr = request.getfixturevalue(which)
    v = tr.vehicle
    m, R, J, g = v.mass, v.wheel_radius, v.wheel_inertia, v.gravity
    g_sin = g * math.sin(math.atan(tr.grade))
    t = tr.t

    def integral(x):
        return float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(t)))

    ke = 0.5 * m * tr.v ** 2 + 0.5 * J * (tr.omega ** 2).sum(1)
    p_in = (tr.torque * tr.omega).sum(1)
    p_slip = (tr.fx * (tr.omega * R - tr.v[:, None])).sum(1)
    p_roll = (tr.rolling_force * tr.omega * R).sum(1)
    p_out = p_slip + p_roll + tr.drag * tr.v + m * g_sin * tr.v
    d_ke = ke[-1] - ke[0]
    scale = integral(np.abs(p_in)) + abs(d_ke) + integral(np.abs(p_out))
    assert abs(integral(p_in) - integral(p_out) - d_ke) < 1e-5 * scale
    # momentum
    impulse = integral(tr.fx.sum(1) - tr.drag - m * g_sin)
    assert m * (tr.v[-1] - tr.v[0]) == pytest.approx(impulse, rel=1e-5, abs=0.01)
    # the tyre slip dissipates (drive: F > 0 and wR > v; brake: both negative)
    assert np.all(p_slip >= -1e-9)


# ------------------------------------------------------------------ step size
def _noisy_signals(truth, cfg):
    from reckf_ros.sim.sensors import _indices
    n, rdt = len(truth), truth.record_dt
    ki = _indices(n, rdt, cfg.imu_rate, 0.0)
    kw = _indices(n, rdt, cfg.wheel_rate, cfg.wheel_offset)
    kv = _indices(n, rdt, cfg.velocity_rate, cfg.velocity_offset)
    return {'specific_force': (truth.specific_force[ki], cfg.imu_noise),
            'omega': (truth.omega[kw], cfg.wheel_speed_noise),
            'torque': (truth.torque[kw], cfg.torque_noise),
            'v': (truth.v[kv], cfg.speed_noise)}


@pytest.mark.parametrize('name, duration', [('acceleration', 2.0), ('deceleration', None)])
def test_halving_the_step_changes_no_recorded_signal_beyond_noise(name, duration, dec):
    sc = scenarios.get(name)
    kw = dict(v0=sc.v0, duration=sc.duration if duration is None else duration,
              grade=sc.grade, stop_speed=sc.stop_speed)
    coarse = dec if name == 'deceleration' else simulate(
        sc.vehicle, sc.powertrain, sc.manoeuvre, substeps=1, **kw)
    fine = simulate(sc.vehicle, sc.powertrain, sc.manoeuvre, substeps=2, **kw)
    assert coarse.dt == 2 * fine.dt == 0.001
    assert len(coarse) == len(fine)
    a, b = _noisy_signals(coarse, sc.sensors), _noisy_signals(fine, sc.sensors)
    for key, (x, sigma) in a.items():
        diff = np.abs(x - b[key][0]).max()
        assert diff < 0.05 * sigma, (key, diff, sigma)


# ------------------------------------------------------------------ scenario shapes
def test_acceleration_shape(acc):
    assert acc.v[0] == pytest.approx(1.0 / 3.6)
    after_ramp = acc.t >= 0.3
    assert np.all(acc.torque[after_ramp] == pytest.approx(160.0))   # 40 % of 400 N m
    assert np.all(acc.torque[acc.t > 0.0] > 0.0)                    # all four drive
    assert np.all(acc.specific_force[after_ramp] > 1.3)
    assert np.all(acc.slip[after_ramp] > 0.003)
    assert np.all(acc.slip[after_ramp] < 0.02)


def test_deceleration_shape(dec):
    t = dec.t
    assert dec.v[0] == pytest.approx(80.0 / 3.6)
    assert np.all(dec.torque[t <= 1.0] == 0.0)                       # coasting
    brake = t >= 1.3
    tq = dec.torque[brake]
    assert np.all(tq < 0)
    front, rear = tq[:, :2].sum(1), tq[:, 2:].sum(1)
    assert np.allclose(front / rear, 65 / 35, rtol=1e-3)             # unequal split
    assert np.all(np.abs(front - rear) > 400.0)
    assert -5.0 < dec.specific_force.min() < -4.0
    assert np.all(dec.specific_force[brake] < -4.0)
    assert 2.0 < dec.v[-1] < 2.5 <= dec.v[-101]
    assert 5.5 < t[-1] < 7.0
    assert dec.slip[brake].min() > -0.05


def test_every_scenario_integrates():
    for name in scenarios.names():
        truth, samples = run(name, duration=0.6)
        assert np.all(np.isfinite(truth.v)) and len(samples['imu']['t_ns']) == 61
