"""``estimate``: outputs per bag, the same path as evaluate, many bags, broken bags."""
import csv
import json
import math
import pathlib
import shutil

import numpy as np
import pytest
import yaml

from reckf_ros import parameters

from reckf_ros.estimators import CGEstimator
from reckf_ros.offline import estimate, evaluate, metrics, protocol
from reckf_ros.offline.bag_io import read_decoded, read_messages, read_raw, topic_types, typestore
from reckf_ros.offline.replay import TOPICS, replay

pytestmark = pytest.mark.slow        # the offline tools end to end

TOP = pathlib.Path(__file__).resolve().parents[1]
FIXTURES = sorted(p.parent for p in (TOP / 'bags').glob('*/metadata.yaml'))


# ------------------------------------------------------------------ helpers
def copy_bag(src, dst, storage='sqlite3', drop=(), keep_only=None, extra=None, params=True):
    """A copy of a bag (raw bytes) in another storage, without ``drop`` topics,
    with ``extra`` = {topic: (msgtype, [(t_ns, raw)])} added."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = typestore()
    types = {t: ty for t, ty in topic_types(src).items() if t not in drop
             and (keep_only is None or t in keep_only)}
    extra = extra or {}
    rows = [(t_ns, topic, raw) for topic, _ty, t_ns, raw in read_raw(src) if topic in types]
    for topic, (msgtype, items) in extra.items():
        types[topic] = msgtype
        rows += [(t_ns, topic, raw) for t_ns, raw in items]
    rows.sort(key=lambda r: r[0])
    plugin = StoragePlugin.SQLITE3 if storage == 'sqlite3' else StoragePlugin.MCAP
    with Writer(dst, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in types.items()}
        for t_ns, topic, raw in rows:
            w.write(conns[topic], t_ns, raw)
    if params:
        shutil.copy(pathlib.Path(src) / 'params.yaml', pathlib.Path(dst) / 'params.yaml')
    return pathlib.Path(dst)


def protocol_params_file(bag, path):
    """The bag's params.yaml with the evaluation protocol's initial values written in."""
    doc = yaml.safe_load((bag / 'params.yaml').read_text())
    wheelbase = doc['cg_node']['ros__parameters'].get(
        'wheelbase', parameters.PARAMS['wheelbase'].default)
    doc['mass_node']['ros__parameters']['initial_mass'] = protocol.PROTOCOL_INITIAL_MASS
    doc['cg_node']['ros__parameters']['initial_front_axle_distance'] = wheelbase / 2.0
    path.write_text(yaml.safe_dump(doc))
    return path


def read_csv(path):
    with open(path, newline='') as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == estimate.CSV_COLUMNS
    return np.array([[float(v) for v in r] for r in rows[1:]])


def output_topics(bag):
    out = {}
    for topic, _ty, t_ns, msg in read_messages(bag):
        out.setdefault(topic, []).append((t_ns, msg))
    return out


# ---------------------------------------------- the same path as evaluate
@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
@pytest.mark.parametrize('fixture', FIXTURES, ids=lambda p: p.name)
def test_estimate_equals_evaluate_exactly(tmp_path, fixture, storage):
    bag = fixture if storage == 'sqlite3' else copy_bag(fixture, tmp_path / fixture.name, 'mcap')
    params = protocol_params_file(fixture, tmp_path / 'protocol.yaml')
    out = tmp_path / 'out'
    assert estimate.main([str(bag), '--params', str(params), '--out', str(out),
                          '--workers', '1']) == 0
    ref = evaluate.evaluate_bag(fixture, algorithms=['reckf'])['reckf']
    got = read_csv(out / fixture.name / 'estimates.csv')
    n = ref.imu_samples
    # the CG answers from the second sample on (its mass is the previous sample's):
    # the CSV's first row carries its prior
    assert got.shape == (n, 7) and len(ref.mass) == n and len(ref.cg) == n - 1
    for col, values in enumerate((ref.mass.t, ref.mass.value, ref.mass.stddev)):
        np.testing.assert_array_equal(got[:, col], values, err_msg=estimate.CSV_COLUMNS[col])
    for col, values in enumerate((ref.cg.value, ref.cg.stddev, ref.cg.height,
                                  ref.cg.height_stddev), 3):
        np.testing.assert_array_equal(got[1:, col], values, err_msg=estimate.CSV_COLUMNS[col])
    cg0 = CGEstimator(ref.cg_estimator.params)
    assert list(got[0, 3:]) == [cg0.estimate, cg0.stddev, cg0.height, cg0.height_stddev]
    # the bag of the estimates: same storage, one message per topic and IMU sample
    result = out / fixture.name
    meta = yaml.safe_load((result / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == storage
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts['/mass'] == counts['/cg/height'] + 1 == n
    assert counts['/mass/stddev'] == counts['/cg/height/stddev'] + 1 == n
    assert meta['message_count'] == sum(counts.values())
    assert meta['starting_time']['nanoseconds_since_epoch'] == min(
        t for _tp, _ty, t, _r in read_raw(fixture, ['/imu']))
    topics = output_topics(result)
    imu_ns = [t_ns for topic, _ty, t_ns, _m in read_raw(fixture, ['/imu'])]
    for topic, values in (('/mass', ref.mass.value), ('/mass/stddev', ref.mass.stddev),
                          ('/cg/front_axle_distance', ref.cg.value),
                          ('/cg/front_axle_distance/stddev', ref.cg.stddev),
                          ('/cg/rear_axle_distance', ref.cg_estimator.params['wheelbase']
                           - ref.cg.value), ('/cg/height', ref.cg.height),
                          ('/cg/height/stddev', ref.cg.height_stddev)):
        stamps = imu_ns if topic.startswith('/mass') else imu_ns[1:]
        assert [t for t, _ in topics[topic]] == stamps, topic         # log time = IMU stamp
        np.testing.assert_array_equal([m.data for _, m in topics[topic]], values, topic)
    diag = topics['/diagnostics']
    assert len(diag) >= int(ref.t_end - ref.t0)                      # 1 Hz of bag time
    names = {s.name for _, m in diag for s in m.status}
    assert names == {'mass_node: mass estimator', 'cg_node: front_axle_distance estimator'}
    last = {s.name: {kv.key: kv.value for kv in s.values} for s in diag[-1][1].status}
    assert last['mass_node: mass estimator']['updates'] == str(ref.mass_estimator.updates)
    # the summary row holds the last estimates
    row = json.loads((out / 'summary.json').read_text())['bags'][0]
    assert row['mass_final_kg'] == ref.mass.value[-1]
    assert row['front_axle_distance_final_m'] == ref.cg.value[-1]
    assert row['cg_height_final_m'] == ref.cg.height[-1]
    assert row['imu_samples'] == n and row['error'] is None


@pytest.mark.parametrize('fixture', FIXTURES, ids=lambda p: p.name)
def test_straight_decoding_gives_the_estimates_rosbags_messages_give(fixture):
    """evaluate/estimate read through reckf_ros.offline.cdr: the estimates are those of rosbags'."""
    def stream(reader):
        return ((topic, t_ns, msg) for topic, _ty, t_ns, msg in reader(fixture, list(TOPICS)))
    fast = replay(stream(read_decoded), algorithm='reckf')
    ref = replay(stream(read_messages), algorithm='reckf')
    for which in ('mass', 'cg'):
        a, b = getattr(fast, which), getattr(ref, which)
        for col in ('t', 'value', 'stddev', 'height'):
            np.testing.assert_array_equal(getattr(a, col), getattr(b, col))


def test_starts_from_the_params_files_initial_values(tmp_path):
    bag = tmp_path / 'drive'
    copy_bag(FIXTURES[0], bag)
    doc = yaml.safe_load((bag / 'params.yaml').read_text())
    doc['mass_node']['ros__parameters']['initial_mass'] = 1111.0
    doc['cg_node']['ros__parameters']['initial_front_axle_distance'] = 1.234
    (bag / 'params.yaml').write_text(yaml.safe_dump(doc))
    assert estimate.main([str(bag), '--out', str(tmp_path / 'out')]) == 0
    got = read_csv(tmp_path / 'out' / 'drive' / 'estimates.csv')
    assert got[0, 1] == 1111.0 and got[0, 3] == 1.234
    # no params.yaml: the defaults
    (bag / 'params.yaml').unlink()
    assert estimate.main([str(bag), '--out', str(tmp_path / 'out2')]) == 0
    got = read_csv(tmp_path / 'out2' / 'drive' / 'estimates.csv')
    assert got[0, 1] == parameters.PARAMS['initial_mass'].default


# ------------------------------------------------------------- many bags
@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """A directory of bags: good ones (two storages, nested) and broken ones."""
    root = tmp_path_factory.mktemp('fleet')
    good = root / 'trips'
    good.mkdir()
    copy_bag(FIXTURES[0], good / 'a_trip')
    copy_bag(FIXTURES[-1], good / 'day2' / 'b_trip', 'mcap')
    broken = root / 'broken'
    broken.mkdir()
    copy_bag(FIXTURES[-1], broken / 'no_wheel_speed', drop=('/wheel_speed',))
    # /imu present but empty
    copy_bag(FIXTURES[-1], broken / 'no_imu', keep_only=set(topic_types(FIXTURES[-1])) - {'/imu'},
             extra={'/imu': ('sensor_msgs/msg/Imu', [])})
    corrupt = copy_bag(FIXTURES[-1], broken / 'corrupt')
    db = next(corrupt.glob('*.db3'))
    db.write_bytes(db.read_bytes()[:2000])                    # truncated database
    (broken / 'not_a_bag').mkdir()
    (broken / 'not_a_bag' / 'notes.txt').write_text('hello')
    return root


def run(args, tmp_path, name):
    out = tmp_path / name
    rc = estimate.main([*map(str, args), '--out', str(out)])
    return rc, out, (out / 'summary.json').read_bytes()


def test_directories_are_searched_and_broken_bags_get_their_error(fleet, tmp_path, capsys):
    rc, out, text = run([fleet, '--workers', '1'], tmp_path, 'one')
    assert rc == 1                                            # some bags had an error
    rows = {pathlib.Path(r['bag']).name: r for r in json.loads(text)['bags']}
    assert set(rows) == {'a_trip', 'b_trip', 'no_wheel_speed', 'no_imu', 'corrupt'}
    assert rows['a_trip']['error'] is None and rows['b_trip']['error'] is None
    assert rows['a_trip']['imu_samples'] > 0
    assert 'lacks the input topic /wheel_speed' in rows['no_wheel_speed']['error']
    assert 'no IMU message' in rows['no_imu']['error']
    assert 'cannot read' in rows['corrupt']['error']
    for name in ('no_wheel_speed', 'no_imu', 'corrupt'):
        r = rows[name]
        assert r['mass_final_kg'] is None and r['imu_samples'] is None
        assert not (out / name).exists()                      # no partial outputs
    assert (out / 'a_trip' / 'estimates.csv').is_file()
    assert (out / 'b_trip' / 'metadata.yaml').is_file()
    # a named path that is no bag and holds none
    rc, _out, text = run([fleet / 'broken' / 'not_a_bag', fleet / 'missing'], tmp_path, 'none')
    errors = {pathlib.Path(r['bag']).name: r['error'] for r in json.loads(text)['bags']}
    assert rc == 1 and 'does not exist' in errors['missing']
    assert 'no metadata.yaml' in errors['not_a_bag']
    table = capsys.readouterr().out
    assert 'error:' in table and '0 of 2 bags estimated' in table


def test_summary_is_byte_identical_whatever_the_workers_and_order(fleet, tmp_path):
    trips, broken = fleet / 'trips', fleet / 'broken'
    _, _, one = run([trips, broken, '--workers', '1'], tmp_path, 'w1')
    _, out2, two = run([broken, trips, '--workers', '2'], tmp_path, 'w2')
    assert one == two
    assert (tmp_path / 'w1' / 'a_trip' / 'estimates.csv').read_bytes() == \
        (out2 / 'a_trip' / 'estimates.csv').read_bytes()
    rows = json.loads(one)['bags']
    assert [r['bag'] for r in rows] == sorted(r['bag'] for r in rows)
    assert all(list(r) == list(estimate.SUMMARY_KEYS) for r in rows)


def test_same_named_bags_get_distinct_outputs(tmp_path):
    for day in ('mon', 'tue'):
        copy_bag(FIXTURES[-1], tmp_path / day / 'trip')
    rc, out, _ = run([tmp_path / 'mon', tmp_path / 'tue', '--workers', '1'], tmp_path, 'o')
    assert rc == 0
    assert (out / 'mon_trip' / 'estimates.csv').is_file()
    assert (out / 'tue_trip' / 'estimates.csv').is_file()


def test_plain_lines_without_a_terminal_and_a_bar_on_one(monkeypatch, capsys, tmp_path):
    import io
    import sys
    rc, _, _ = run([FIXTURES[-1], '--workers', '1'], tmp_path, 'plain')
    err = capsys.readouterr().err
    assert rc == 0 and 'estimate: [1/1]' in err and '%|' not in err

    class Tty(io.StringIO):
        def isatty(self):
            return True
    tty = Tty()
    monkeypatch.setattr(sys, 'stderr', tty)
    rc, _, _ = run([*FIXTURES, '--workers', '1'], tmp_path, 'bar')
    assert rc == 0 and 'bags' in tty.getvalue() and '%|' in tty.getvalue()


def test_plots_show_the_estimates(tmp_path):
    rc, out, _ = run([FIXTURES[-1], '--workers', '1', '--plots'], tmp_path, 'plots')
    name = FIXTURES[-1].name
    assert rc == 0 and (out / name / f'{name}_mass.png').is_file()


def test_usage_errors(tmp_path, capsys):
    for args in (['--workers', '0'], ['--params', str(tmp_path / 'none.yaml')]):
        with pytest.raises(SystemExit) as exc:
            estimate.main([str(FIXTURES[-1]), '--out', str(tmp_path), *args])
        assert exc.value.code == 2


def test_on_a_local_dask_cluster(tmp_path):
    """--scheduler: the test starts a local cluster (2 worker processes) and stops it."""
    distributed = pytest.importorskip('distributed', reason='pip install .[fleet]')
    bags = tmp_path / 'bags'
    for i, f in enumerate(FIXTURES * 2):
        copy_bag(f, bags / f'trip{i}')
    _, _, local = run([bags, '--workers', '1'], tmp_path, 'local')
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=':0', silence_logs=40) as cluster:
        rc, out, remote = run([bags, '--scheduler', cluster.scheduler_address], tmp_path, 'dask')
    assert rc == 0 and remote == local
    assert len(json.loads(remote)['bags']) == 2 * len(FIXTURES)


# ----------------------------------------------------------- evaluate's part
def test_evaluate_without_ground_truth_prints_the_estimates_unscored(tmp_path, capsys):
    bag = copy_bag(FIXTURES[0], tmp_path / 'real_log',
                   drop=('/ground_truth/mass', '/ground_truth/front_axle_distance',
                         '/ground_truth/cg_height'))
    path = tmp_path / 'r.json'
    assert evaluate.main([str(bag), '--json', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'no ground truth' in out and 'unscored' in out and 'final mass' in out
    doc = json.loads(path.read_text())
    for res in doc['results'].values():
        assert res['mass_rmse_kg'] is None and res['front_axle_distance_rmse_m'] is None
        assert isinstance(res['cg_height_final_m'], float)
        assert 'cg_height_rmse_m' not in res


def test_evaluate_scores_the_cg_height_against_its_truth(tmp_path):
    from reckf_ros.offline.cdr import encode_float64
    src = FIXTURES[0]
    truth = [(t_ns, encode_float64(0.60)) for _tp, _ty, t_ns, _r in
             read_raw(src, ['/ground_truth/mass'])]
    bag = copy_bag(src, tmp_path / 'acceleration', drop=('/ground_truth/cg_height',),
                   extra={'/ground_truth/cg_height': ('std_msgs/msg/Float64', truth)})
    path = tmp_path / 'r.json'
    assert evaluate.main([str(bag), '--algorithm', 'reckf', '--json', str(path)]) == 0
    res = json.loads(path.read_text())['results']['reckf']
    h = res['cg_height_final_m']
    consistency = metrics.CONSISTENCY_KEYS['h']
    assert [k for k in res if k.startswith('cg_height_') and k not in consistency] == [
        'cg_height_final_m', 'cg_height_rmse_m', 'cg_height_final_error_m']
    assert all(k in res for k in consistency)
    assert res['cg_height_final_error_m'] == pytest.approx(h - 0.60, abs=1e-12)
    ref = evaluate.evaluate_bag(bag, algorithms=['reckf'])['reckf']
    assert res['cg_height_rmse_m'] == pytest.approx(
        math.sqrt(np.mean((ref.cg.height - 0.60) ** 2)), abs=1e-12)
