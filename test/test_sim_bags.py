"""The simulator's bags: layout, determinism, the committed fixtures. No ROS needed."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from reckf_ros import parameters

from reckf_ros.offline import bag_io
from reckf_ros.offline.bag_io import BAG_TOPICS, read_messages, read_raw, stamp_ns, topic_types
from reckf_ros.sim import scenarios
from reckf_ros.simulate import generate, main

pytestmark = pytest.mark.sim

BAGS = Path(__file__).resolve().parent.parent / 'bags'
FIXTURES = scenarios.FIXTURES

SPEC_TOPICS = {   # interface.md: input topics plus ground truth
    '/wheel_torque': 'sensor_msgs/msg/JointState',
    '/wheel_speed': 'sensor_msgs/msg/JointState',
    '/imu': 'sensor_msgs/msg/Imu',
    '/velocity': 'geometry_msgs/msg/TwistStamped',
    '/ground_truth/mass': 'std_msgs/msg/Float64',
    '/ground_truth/front_axle_distance': 'std_msgs/msg/Float64',
    '/ground_truth/cg_height': 'std_msgs/msg/Float64',
}


def _storage_files(bag: Path):
    return sorted(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))


def _check_layout(bag: Path, truth_mass: float, truth_a: float, imu_hz=100.0,
                  truth_h: float | None = None):
    assert (bag / 'metadata.yaml').is_file() and (bag / 'params.yaml').is_file()
    assert len(_storage_files(bag)) == 1
    assert topic_types(bag) == SPEC_TOPICS
    stamps = {t: [] for t in SPEC_TOPICS}
    last = -1
    for topic, msgtype, t_ns, msg in read_messages(bag):
        assert t_ns >= last
        last = t_ns
        assert msgtype == SPEC_TOPICS[topic]
        stamps[topic].append(t_ns)
        s = stamp_ns(msg)
        if s is not None:
            assert s == t_ns, topic                         # header.stamp = log time
        if msgtype == 'sensor_msgs/msg/JointState':
            # a steered vehicle (turns) adds its steering joints to wheel_speed
            names = list(msg.name)
            assert names[:4] == parameters.DEFAULT_WHEEL_JOINTS
            assert len(names) == 4 or (topic == '/wheel_speed' and len(names) == 6)
            assert len(msg.position) == (0 if len(names) == 4 else 6)
            used, unused = ((msg.effort, msg.velocity) if topic == '/wheel_torque'
                            else (msg.velocity, msg.effort))
            assert len(used) == len(names) and len(unused) == 0
            assert np.all(np.isfinite(used))
        elif topic == '/imu':
            assert msg.orientation_covariance[0] == -1.0
            assert math.isfinite(msg.linear_acceleration.x)
        elif topic == '/velocity':
            assert math.isfinite(msg.twist.linear.x)
        elif topic == '/ground_truth/mass':
            assert msg.data == truth_mass
        elif topic == '/ground_truth/front_axle_distance':
            assert msg.data == truth_a
        elif topic == '/ground_truth/cg_height' and truth_h is not None:
            assert msg.data == truth_h
    rates = {'/imu': imu_hz, '/wheel_torque': 100.0, '/wheel_speed': 100.0,
             '/velocity': 50.0, '/ground_truth/mass': 10.0,
             '/ground_truth/front_axle_distance': 10.0, '/ground_truth/cg_height': 10.0}
    for topic, hz in rates.items():
        d = np.diff(np.asarray(stamps[topic], dtype=np.int64))
        assert np.all(d == int(round(1e9 / hz))), topic
    return stamps


# ------------------------------------------------------------------ fixtures
@pytest.mark.parametrize('name', FIXTURES)
def test_fixture_layout_and_topics(name):
    bag = BAGS / name
    sc = scenarios.get(name)
    stamps = _check_layout(bag, sc.vehicle.mass, sc.vehicle.front_axle_distance,
                           truth_h=sc.vehicle.cg_height)
    imu = np.asarray(stamps['/imu'])
    wheel = np.asarray(stamps['/wheel_speed'])
    off = (wheel[0] - imu[0]) / 1e6
    assert 0 < off < 10                                       # a few ms after the IMU
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] in (8, 9) and meta['storage_identifier'] == 'sqlite3'
    sizes = sum(p.stat().st_size for p in bag.iterdir())
    assert sizes < 3_000_000


@pytest.mark.parametrize('name', FIXTURES)
def test_fixture_params_file(name):
    bag = BAGS / name
    sc = scenarios.get(name)
    for node in parameters.BOTH:
        raw = parameters.load_params_file(bag / 'params.yaml', node)
        assert set(raw) == set(parameters.names_for(node))
        vals = parameters.resolve(node, raw)
        for key, value in sc.vehicle.estimator_params().items():
            if key in vals:                                  # (a CG-only tyre figure)
                assert vals[key] == value, key
        assert vals['wheel_joints'] == parameters.DEFAULT_WHEEL_JOINTS
        if node == parameters.MASS:
            assert vals['accel_noise_stddev'] == 0.10
            assert vals['initial_mass'] == parameters.PARAMS['initial_mass'].default
        else:
            assert (vals['initial_front_axle_distance']
                    == parameters.PARAMS['initial_front_axle_distance'].default)


@pytest.fixture(scope='module')
def fresh(tmp_path_factory):
    """The fixtures regenerated through the CLI with the default seed."""
    root = tmp_path_factory.mktemp('fresh')
    out = {}
    for name in FIXTURES:
        assert main(['--scenario', name, '--out', str(root / name)]) == 0
        out[name] = root / name
    return out


def _fields(msg, prefix=''):
    """(path, value) of every leaf field of a rosbags message, arrays as arrays."""
    for name in getattr(msg, '__dataclass_fields__', ()):
        if name == '__msgtype__':
            continue
        value = getattr(msg, name)
        if hasattr(value, '__dataclass_fields__'):
            yield from _fields(value, f'{prefix}{name}.')
        elif isinstance(value, list):
            for i, item in enumerate(value):
                yield from (_fields(item, f'{prefix}{name}[{i}].')
                            if hasattr(item, '__dataclass_fields__') else [(f'{prefix}{name}[{i}]', item)])
        else:
            yield f'{prefix}{name}', value


def assert_same_message(a, b, typestore, rtol=1e-12):
    """Same topic, type, stamp, strings and integers; floats equal to round-off.

    Byte-identical bags need the same numpy build: its vectorised sin/exp may differ
    in the last bit between releases (2.4.6 against the one that wrote the fixtures),
    which moves a float's last byte and nothing else.
    """
    assert a[:3] == b[:3]                                # topic, type, log time
    if a[3] == b[3]:
        return
    ma, mb = (typestore.deserialize_cdr(x[3], x[1]) for x in (a, b))
    fa, fb = list(_fields(ma)), list(_fields(mb))
    assert [k for k, _ in fa] == [k for k, _ in fb], a[:3]
    for (key, va), (_, vb) in zip(fa, fb):
        if isinstance(va, (float, np.ndarray)) and np.asarray(va).dtype.kind == 'f':
            np.testing.assert_allclose(va, vb, rtol=rtol, atol=1e-12, err_msg=f'{a[:3]} {key}')
        else:
            assert np.array_equal(va, vb) if isinstance(va, np.ndarray) else va == vb, (a[:3], key)


@pytest.mark.parametrize('name', FIXTURES)
def test_committed_fixture_equals_a_fresh_simulate_run(name, fresh):
    committed = list(read_raw(BAGS / name))
    regenerated = list(read_raw(fresh[name]))
    assert len(committed) == len(regenerated)
    ts = bag_io.typestore()
    for a, b in zip(committed, regenerated):
        assert_same_message(a, b, ts)
    for f in ('params.yaml', 'truth.yaml'):
        assert (BAGS / name / f).read_text() == (fresh[name] / f).read_text(), f
    meta = lambda p: yaml.safe_load((p / 'metadata.yaml').read_text())
    assert meta(BAGS / name) == meta(fresh[name])


def _fit_mass(bag, min_force=400.0):
    """Least squares: a_imu + g f_roll = F / m with F = sum (T - J dw/dt)/R - drag."""
    p = parameters.resolve(parameters.MASS,
                           parameters.load_params_file(bag / 'params.yaml', parameters.MASS))
    R, J, g, f = p['wheel_radius'], p['wheel_inertia'], p['gravity'], p['rolling_resistance']
    cda = 0.5 * p['air_density'] * p['drag_coefficient'] * p['frontal_area']
    cols = {'/imu': [], '/wheel_torque': [], '/wheel_speed': [], '/velocity': []}
    for topic, _, t, msg in read_messages(bag, list(cols)):
        if topic == '/imu':
            cols[topic].append((t, msg.linear_acceleration.x))
        elif topic == '/wheel_torque':
            cols[topic].append((t, float(np.sum(msg.effort))))
        elif topic == '/wheel_speed':
            cols[topic].append((t, *msg.velocity))
        else:
            cols[topic].append((t, msg.twist.linear.x))
    arr = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    t0 = arr['/imu'][0, 0]
    for v in arr.values():
        v[:, 0] = (v[:, 0] - t0) * 1e-9
    tw, w = arr['/wheel_speed'][:, 0], arr['/wheel_speed'][:, 1:]
    # wheel acceleration: local 5-point least-squares slope
    k = np.array([-2, -1, 0, 1, 2], dtype=float)
    wd = np.full_like(w, np.nan)
    for i in range(2, len(tw) - 2):
        wd[i] = k @ w[i - 2:i + 3] / (10.0 * (tw[1] - tw[0]))
    good = np.isfinite(wd[:, 0])
    tq = np.interp(tw, arr['/wheel_torque'][:, 0], arr['/wheel_torque'][:, 1])
    force = (tq - J * wd.sum(1)) / R
    ti, ax = arr['/imu'][:, 0], arr['/imu'][:, 1]
    v = np.interp(ti, arr['/velocity'][:, 0], arr['/velocity'][:, 1])
    F = np.interp(ti, tw[good], force[good]) - cda * v * np.abs(v)
    y = ax + g * f
    use = np.abs(F) > min_force
    inv_m = np.sum(F[use] * y[use]) / np.sum(F[use] ** 2)
    return 1.0 / inv_m, int(use.sum())


@pytest.mark.parametrize('name', FIXTURES)
def test_least_squares_mass_from_the_fixture(name):
    m, n = _fit_mass(BAGS / name)
    assert n > 300
    assert abs(m - 1270.0) < 0.03 * 1270.0, m


def test_fixture_scenario_shapes():
    def series(bag, topic, field):
        return [(t, field(msg)) for _, _, t, msg in read_messages(bag, [topic])]

    acc = BAGS / 'acceleration'
    v = series(acc, 'velocity', lambda m: m.twist.linear.x)
    assert v[0][1] == pytest.approx(1.0 / 3.6, abs=0.1)
    t0 = v[0][0]
    tq = np.array([e for t, e in series(acc, 'wheel_torque', lambda m: list(m.effort))
                   if t - t0 > 0.2e9])
    assert np.all(tq > 0)                                   # all four wheels drive
    assert 11.9 < (v[-1][0] - t0) * 1e-9 <= 12.0

    dec = BAGS / 'deceleration'
    v = series(dec, 'velocity', lambda m: m.twist.linear.x)
    assert v[0][1] == pytest.approx(80.0 / 3.6, abs=0.1)
    assert v[-1][1] < 3.0
    t0 = v[0][0]
    rows = series(dec, 'wheel_torque', lambda m: list(m.effort))
    t = np.array([(r[0] - t0) * 1e-9 for r in rows])
    tq = np.array([r[1] for r in rows])
    braking = np.abs(tq).sum(1) > 40.0                        # 10 x the noise
    t_brake = t[np.argmax(braking)]
    assert 1.0 <= t_brake < 1.1                               # braking from t = 1 s
    assert np.all(braking[t > 1.1])
    late = t > 1.4
    front, rear = tq[late, :2].sum(1), tq[late, 2:].sum(1)
    assert np.all(front < rear - 300.0)                       # unequal: more at the front
    assert np.median(front / rear) == pytest.approx(65 / 35, rel=0.01)
    ax = np.array([m.linear_acceleration.x for _, _, _, m in read_messages(dec, ['imu'])])
    assert -5.0 < np.mean(ax[200:400]) < -4.0                 # t = 2..4 s


# ------------------------------------------------------------------ determinism
@pytest.mark.parametrize('storage', bag_io.STORAGES)
def test_same_seed_gives_identical_bytes(storage, tmp_path):
    for d in ('a', 'b'):
        generate('deceleration', tmp_path / d / 'bag', seed=3, storage=storage, duration=1.5)
    for d in ('c',):
        generate('deceleration', tmp_path / d / 'bag', seed=4, storage=storage, duration=1.5)
    files = sorted(f.name for f in (tmp_path / 'a' / 'bag').iterdir())
    assert files == sorted(f.name for f in (tmp_path / 'b' / 'bag').iterdir())
    for name in files:
        assert ((tmp_path / 'a' / 'bag' / name).read_bytes()
                == (tmp_path / 'b' / 'bag' / name).read_bytes()), name
    sf = _storage_files(tmp_path / 'a' / 'bag')[0].name
    assert ((tmp_path / 'a' / 'bag' / sf).read_bytes()
            != (tmp_path / 'c' / 'bag' / sf).read_bytes())


def test_mcap_and_sqlite_hold_the_same_messages(tmp_path):
    generate('acceleration', tmp_path / 's' / 'bag', storage='sqlite3', duration=1.0)
    generate('acceleration', tmp_path / 'm' / 'bag', storage='mcap', duration=1.0)
    assert _storage_files(tmp_path / 'm' / 'bag')[0].suffix == '.mcap'
    a = list(read_raw(tmp_path / 's' / 'bag'))
    b = list(read_raw(tmp_path / 'm' / 'bag'))
    assert a == b and len(a) > 350      # same order too


@pytest.mark.parametrize('name', scenarios.names())
def test_every_scenario_bag_has_the_spec_topics(name, tmp_path):
    assert main(['--scenario', name, '--out', str(tmp_path / name), '--duration', '1.0']) == 0
    sc = scenarios.get(name)
    _check_layout(tmp_path / name, sc.vehicle.mass, sc.vehicle.front_axle_distance)
    vals = parameters.load_params_file(tmp_path / name / 'params.yaml', parameters.CG)
    assert vals['wheelbase'] == sc.vehicle.wheelbase


# ------------------------------------------------------------------ readers
def test_readers_filter_and_order():
    bag = BAGS / 'deceleration'
    with_slash = list(read_raw(bag, ['/imu']))
    without = list(read_raw(bag, ['imu']))
    assert with_slash == without and {r[0] for r in without} == {'/imu'}
    assert list(read_raw(bag, ['no_such_topic'])) == []
    two = list(read_messages(bag, ['imu', 'velocity']))
    assert {r[0] for r in two} == {'/imu', '/velocity'}
    ts = [r[2] for r in two]
    assert ts == sorted(ts)
    counts = bag_io.message_counts(bag)
    assert counts['/imu'] == len(without)
    assert set(counts) == set(BAG_TOPICS)


# ------------------------------------------------------------------ CLI
def test_cli_refuses_to_overwrite_and_rejects_unknown_scenarios(tmp_path, capsys):
    out = tmp_path / 'bag'
    assert main(['--scenario', 'acceleration', '--out', str(out), '--duration', '0.5']) == 0
    first = list(read_raw(out))
    assert main(['--scenario', 'acceleration', '--out', str(out), '--duration', '0.5']) == 2
    assert 'not empty' in capsys.readouterr().err
    assert main(['--scenario', 'acceleration', '--out', str(out), '--duration', '0.7',
                 '--force']) == 0
    assert len(list(read_raw(out))) > len(first)
    (out / 'notes.txt').write_text('mine')
    assert main(['--scenario', 'acceleration', '--out', str(out), '--force']) == 2
    assert (out / 'notes.txt').exists()
    with pytest.raises(SystemExit) as err:
        main(['--scenario', 'no_such', '--out', str(tmp_path / 'x')])
    assert err.value.code == 2
    assert 'unknown scenario' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()
    assert main(['--list']) == 0
    listed = capsys.readouterr().out
    for name in scenarios.names():
        assert name in listed


def test_fixture_comparison_allows_round_off_and_nothing_more():
    """The fixture check above passes a last-bit difference and fails anything larger."""
    ts = bag_io.typestore()
    first = next(m for m in read_raw(BAGS / 'acceleration') if m[0] == '/imu')
    msg = ts.deserialize_cdr(first[3], first[1])
    x = msg.linear_acceleration.x

    def with_ax(value):
        msg.linear_acceleration.x = value
        return (*first[:3], bytes(ts.serialize_cdr(msg, first[1])))

    assert_same_message(first, with_ax(np.nextafter(x, 1.0)), ts)
    with pytest.raises(AssertionError):
        assert_same_message(first, with_ax(x * (1 + 1e-9)), ts)
    with pytest.raises(AssertionError):
        assert_same_message(first, (first[0], first[1], first[2] + 1, first[3]), ts)
