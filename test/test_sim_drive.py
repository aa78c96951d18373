"""The ``drive`` scenario's bag (every effect on), measured in its recorded data.

The bag comes from conftest's cached ``drive_bag`` (simulated once, about a
minute, then reused from ``.cache/sim-bags`` while the simulator's sources are
unchanged; test/sim_cache.py). Each check reads
what a user's vehicle would send, against the simulator's ``truth.yaml``.
No ROS needed.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from reckf_ros import parameters
from reckf_ros.offline.bag_io import read_messages, read_raw
from reckf_ros.sim import effects as fx
from reckf_ros.sim.scenarios import DRIVE_ROAD
from reckf_ros.sim.vehicle import VehicleParams
from reckf_ros.simulate import main

pytestmark = pytest.mark.sim

NOMINAL = VehicleParams()


@pytest.fixture(scope='module')
def drive(drive_bag):
    """Columns of the drive bag: t (s from the first message), values; plus truth.yaml."""
    cols = {k: [] for k in ('imu', 'gyro', 'wcov', 'torque', 'wspeed', 'vel', 'mass', 'a', 'h')}
    t0 = None
    for topic, _, t_ns, msg in read_messages(drive_bag):
        t0 = t_ns if t0 is None else t0
        t = (t_ns - t0) * 1e-9
        if topic == '/imu':
            cols['imu'].append((t, msg.linear_acceleration.x))
            cols['gyro'].append((t, msg.angular_velocity.y))
            cols['wcov'].append(msg.angular_velocity_covariance[0])
        elif topic == '/wheel_torque':
            cols['torque'].append((t, *msg.effort))
        elif topic == '/wheel_speed':
            cols['wspeed'].append((t, *msg.velocity))
        elif topic == '/velocity':
            cols['vel'].append((t, msg.twist.linear.x))
        elif topic == '/ground_truth/mass':
            cols['mass'].append((t, msg.data))
        elif topic == '/ground_truth/front_axle_distance':
            cols['a'].append((t, msg.data))
        elif topic == '/ground_truth/cg_height':
            cols['h'].append((t, msg.data))
    out = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    out['truth'] = yaml.safe_load((drive_bag / 'truth.yaml').read_text())
    out['bag'] = drive_bag
    return out


def _mean_in(t, x, lo, hi):
    sel = (t >= lo) & (t < hi)
    return float(np.median(x[sel])), int(sel.sum())


def _smooth_slope(t, v, window=1.0):
    """dv/dt by a centred least-squares line over ``window`` s."""
    dt = t[1] - t[0]
    n = int(round(window / dt)) | 1
    k = np.arange(n) - n // 2
    kern = k / (np.sum(k * k) * dt)
    return np.convolve(v, kern[::-1], mode='same')


# ------------------------------------------------------------------ what the user is told
def test_params_file_holds_the_nominal_vehicle_and_truth_yaml_the_true_one(drive):
    bag, truth = drive['bag'], drive['truth']
    for node in parameters.BOTH:
        vals = parameters.resolve(node, parameters.load_params_file(bag / 'params.yaml', node))
        for key, value in NOMINAL.estimator_params().items():
            if key in vals:                                  # (a CG-only tyre figure)
                assert vals[key] == value, key               # nominal, never the true
    v = truth['vehicle']
    assert v['rolling_radius'] == pytest.approx(NOMINAL.wheel_radius * 0.985)
    assert v['lever_radius'] == NOMINAL.wheel_radius
    assert v['slip_stiffness_front'] == pytest.approx(0.8 * NOMINAL.slip_stiffness_front)
    assert v['slip_stiffness_rear'] == pytest.approx(0.8 * NOMINAL.slip_stiffness_rear)
    assert v['rolling_resistance'] == pytest.approx(1.3 * NOMINAL.rolling_resistance)
    assert v['drag_coefficient'] == pytest.approx(1.15 * NOMINAL.drag_coefficient)
    assert truth['sensors']['imu_bias'] == 0.05
    assert sorted(truth['effects']) == sorted(fx.ALL)
    text = (bag / 'params.yaml').read_text()
    assert '0.30535' not in text and '22.4' not in text and '0.0156' not in text


def test_imu_carries_the_pitch_rate_with_a_real_covariance(drive):
    cov = drive['wcov']
    assert np.all(cov == drive['truth']['sensors']['gyro_noise'] ** 2) and cov[0] > 0


# ------------------------------------------------------------------ the phases
def test_drive_has_every_phase_the_issue_lists(drive):
    vel, tq = drive['vel'], drive['torque']
    t, v = vel[:, 0], vel[:, 1]
    assert t[-1] >= 120.0
    slope = _smooth_slope(t, v)
    total = np.interp(t, tq[:, 0], np.median(tq[:, 1:], axis=1) * 4)   # outlier-proof
    phases = drive['truth']['phases']
    kinds = [p['kind'] for p in phases]
    for kind in ('coast', 'throttle', 'cruise', 'brake', 'regen', 'stop'):
        assert kind in kinds, kind
    levels = {'throttle': [], 'brake': [], 'regen': [], 'stop': []}
    for p in phases:
        lo, hi = p['start_s'] + 1.0, p['end_s'] - 0.3
        if hi - lo < 1.0:
            continue
        a, n = _mean_in(t, slope, lo, hi)
        torque, _ = _mean_in(t, total, lo, hi)
        if p['kind'] == 'coast':
            # no torque at all; rolling, drag and the grade (|g sin| <= 0.59) only
            assert abs(torque) < 20.0 and -1.0 < a < 0.6 and n > 100
        elif p['kind'] == 'cruise':
            assert abs(a) < 0.1, p                                          # speed held
        elif p['kind'] in levels and p['kind'] != 'stop':
            levels[p['kind']].append(a)
    acc = sorted(levels['throttle'])
    brk = sorted(levels['brake'] + levels['regen'])
    assert len(acc) >= 4 and acc[0] > 0.2 and acc[-1] - acc[0] > 1.0, acc   # several levels
    assert len(brk) >= 4 and brk[-1] < -1.0 and brk[-1] - brk[0] > 2.0, brk
    assert max(v) > 80 / 3.6 and min(slope) < -4.0 and max(slope) > 1.8


def test_stop_of_ten_seconds_with_the_load_change_then_driving_on(drive):
    vel = drive['vel']
    t, v = vel[:, 0], vel[:, 1]
    still = np.abs(v) < 0.1                                   # 5 x the speed noise
    idx = np.flatnonzero(still)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    stop = max(runs, key=len)
    t_in, t_out = t[stop[0]], t[stop[-1]]
    assert t_out - t_in >= 10.0
    m, a, h = drive['mass'], drive['a'], drive['h']
    before = m[:, 0] < t_in
    after = m[:, 0] > t_out
    assert np.all(m[before, 1] == 1270.0) and np.all(m[after, 1] == 1520.0)
    change = (m[:, 1] != 1270.0) & (m[:, 1] != 1520.0)
    assert np.all((m[change, 0] > t_in) & (m[change, 0] < t_out))     # only while it stands
    lc = drive['truth']['load_change']
    assert lc['cargo_kg'] == 250.0
    # the CG moves with the cargo (behind the CG): a and h rise, consistently
    a1 = (1270.0 * 1.015 + 250.0 * lc['cargo_x_behind_front_axle_m']) / 1520.0
    h1 = (1270.0 * 0.55 + 250.0 * lc['cargo_height_m']) / 1520.0
    assert np.all(a[before, 1] == 1.015) and a[after, 1] == pytest.approx(a1)
    assert np.all(h[before, 1] == 0.55) and h[after, 1] == pytest.approx(h1)
    assert a1 - 1.015 > 0.2 and h1 - 0.55 > 0.03
    assert np.diff(m[:, 0]).max() <= 1.0                      # truth at >= 1 Hz
    assert v[t > t_out + 10.0].max() > 10.0                   # and drives on


def test_grade_follows_the_distance_between_minus_and_plus_six_percent(drive):
    """ax - dv/dt - bias = g sin(theta + phi): the road angle, seen in the data."""
    vel, imu = drive['vel'], drive['imu']
    t, v = vel[:, 0], vel[:, 1]
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    slope = _smooth_slope(t, v)
    ax = np.interp(t, imu[:, 0], _median5(imu[:, 1]))
    n = 51                                                    # 1 s of velocity samples
    resid = np.convolve(ax - slope - 0.05, np.ones(n) / n, mode='same')
    g_meas = np.tan(np.arcsin(np.clip(resid / 9.81, -1, 1)))
    true = DRIVE_ROAD.grades(x)
    moving = (v > 3.0) & (t > 2.0) & (t < t[-1] - 2.0)
    moving &= t < drive['truth']['load_change']['start_s']    # before the cargo settles the body
    err = g_meas[moving] - true[moving]
    assert np.sqrt(np.mean(err ** 2)) < 0.01                  # pitch and lag: < 1 %
    assert true.min() == pytest.approx(-0.06) and true.max() == pytest.approx(0.06)
    assert g_meas[v > 3].min() < -0.05 and g_meas[v > 3].max() > 0.05
    st = drive['truth']['standstills_s'][0]
    assert DRIVE_ROAD.grade(float(np.interp(st[0], t, x))) == 0.0        # stands on the level


def _median5(x):
    pad = np.pad(x, 2, mode='edge')
    return np.median(np.lib.stride_tricks.sliding_window_view(pad, 5), axis=1)


# ------------------------------------------------------------------ effects, in the data
def test_rolling_radius_is_off_the_nominal(drive):
    """Wheel speed x nominal R against the ground speed where the tyre carries little."""
    ws, vel, tq = drive['wspeed'], drive['vel'], drive['torque']
    t = vel[:, 0]
    w = np.interp(t, ws[:, 0], np.median(ws[:, 1:], axis=1))
    torque = np.interp(t, tq[:, 0], np.median(tq[:, 1:], axis=1) * 4)
    light = (vel[:, 1] > 8.0) & (np.abs(torque) < 60.0)      # coasting, light cruising
    ratio = np.median(vel[light, 1] / (w[light] * NOMINAL.wheel_radius))
    true = drive['truth']['vehicle']['rolling_radius'] / NOMINAL.wheel_radius
    assert light.sum() > 500
    assert ratio == pytest.approx(true, abs=0.002)           # slip there: ~f_roll / C_x
    assert 1.0 - ratio > 0.01


def test_accelerometer_offsets_at_standstill(drive):
    """At rest the IMU reads bias + g sin(theta + phi): 0.05 before, + the settle after."""
    imu = drive['imu']
    tr = drive['truth']
    (t_in, t_out), = tr['standstills_s']
    lc = tr['load_change']
    before, n1 = _mean_in(imu[:, 0], imu[:, 1], t_in + 0.5, lc['start_s'])
    after, n2 = _mean_in(imu[:, 0], imu[:, 1], lc['end_s'] + 1.0, t_out)
    assert before == pytest.approx(tr['sensors']['imu_bias'], abs=0.03) and n1 > 200
    k = tr['sensors']['pitch']['axle_spring_rate_n_per_m']
    L = tr['vehicle']['wheelbase']
    d_rear = 250.0 * 9.81 * lc['cargo_x_behind_front_axle_m'] / L
    d_front = 250.0 * 9.81 - d_rear
    phi = (d_rear - d_front) / (k * L)                        # the rear settles
    assert after - before == pytest.approx(9.81 * math.sin(phi), abs=0.03) and n2 > 300
    assert math.degrees(phi) == pytest.approx(0.78, abs=0.02)


def test_outliers_are_about_one_percent_of_imu_torque_and_wheel_speed(drive):
    cases = {'imu': (drive['imu'][:, 1:], 0.15), 'torque': (drive['torque'][:, 1:], 1.0),
             'wspeed': (drive['wspeed'][:, 1:], 0.005)}
    counts = drive['truth']['sensors']['outliers']
    for name, (x, sigma) in cases.items():
        frac = _outlier_fraction(x, sigma)
        assert 0.007 < frac < 0.013, (name, frac)
    assert all(0.007 < c / len(drive['imu']) < 0.013 for c in counts.values())


def _outlier_fraction(x, sigma):
    """Messages with a value > 10 sigma off the median of its 5 neighbours."""
    flagged = np.zeros(len(x), dtype=bool)
    for j in range(x.shape[1]):
        flagged |= np.abs(x[:, j] - _median5(x[:, j])) > 10.0 * sigma
    return flagged.mean()


def test_body_pitch_from_the_gyro_follows_the_acceleration(drive):
    """-integral of w_y is theta + phi: remove the road, regress phi on dv/dt."""
    vel, gyro = drive['vel'], drive['gyro']
    t, v = vel[:, 0], vel[:, 1]
    tg = gyro[:, 0]
    wy = _median5(gyro[:, 1])
    angle = -np.concatenate([[0.0], np.cumsum(0.5 * (wy[1:] + wy[:-1]) * np.diff(tg))])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    theta = np.arctan(DRIVE_ROAD.grades(np.interp(tg, t, x)))
    phi = angle - theta
    acc = np.interp(tg, t, _smooth_slope(t, v))
    pre = (tg > 1.0) & (tg < drive['truth']['load_change']['start_s'])
    A = np.c_[acc[pre], np.ones(pre.sum())]
    gain, _ = np.linalg.lstsq(A, phi[pre], rcond=None)[0]
    deg_per_g = math.degrees(gain) * 9.81
    assert 1.2 < deg_per_g < 1.7, deg_per_g                   # 1.5 deg/g, lagged


# ------------------------------------------------------------------ regeneration
def test_a_shorter_run_regenerates_the_bag_message_for_message(drive, tmp_path):
    """The simulation is causal and each noise stream draws one value per
    sample, so ``--duration 10`` is the first 10 s of the cached drive exactly;
    and two runs are byte-identical."""
    bags = [tmp_path / d / 'drive' for d in ('a', 'b')]
    for out in bags:
        assert main(['--scenario', 'drive', '--out', str(out), '--duration', '10']) == 0
    for f in sorted(p.name for p in bags[0].iterdir()):
        assert (bags[0] / f).read_bytes() == (bags[1] / f).read_bytes(), f
    short = list(read_raw(bags[0]))
    t_end = short[-1][2]
    full = [r for r in read_raw(drive['bag']) if r[2] <= t_end]
    assert len(full) == len(short) > 3000
    assert full == short
    assert ((bags[0] / 'params.yaml').read_text()
            == (drive['bag'] / 'params.yaml').read_text())
