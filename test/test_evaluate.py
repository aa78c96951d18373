"""The offline driver (replay) and the ``evaluate`` command on the fixture bags."""
import json
import math
import pathlib
import shutil
from types import SimpleNamespace as NS

import numpy as np
import pytest
import yaml

from reckf_ros import parameters

from reckf_ros.offline import evaluate, metrics, protocol
from reckf_ros.nodes.conversions import MessageFeeder
from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.offline.replay import TRUTH_A, TRUTH_MASS, replay
from synthetic import TRUTH, drive

pytestmark = pytest.mark.slow        # the fixture bags through evaluate

TOP = pathlib.Path(__file__).resolve().parents[1]
BAGS = {name: TOP / 'bags' / name for name in ('acceleration', 'deceleration')}
JOINTS = parameters.DEFAULT_WHEEL_JOINTS
T0 = 1000.0        # stamps far from zero, as in a real bag


# ------------------------------------------------------- synthetic messages
def _stamp(t):
    ns = int(round(t * 1e9))
    return NS(sec=ns // 10**9, nanosec=ns % 10**9)


def _hdr(t):
    return NS(stamp=_stamp(t), frame_id='')


def synthetic_stream(seconds=4.0, truth_mass=None, **kw):
    """(topic, t_ns, msg) of synthetic.drive as duck-typed messages, in log-time order."""
    for k, (t, torques, omegas, v, a_x, _) in enumerate(drive(seconds=seconds, **kw)):
        t = T0 + t
        ns = int(round(t * 1e9))
        if k % 100 == 0:
            m = TRUTH['m'] if truth_mass is None else truth_mass(t - T0)
            yield '/ground_truth/mass', ns, NS(data=m)
            yield '/ground_truth/front_axle_distance', ns, NS(data=TRUTH['a'])
        yield '/wheel_torque', ns, NS(header=_hdr(t), name=list(JOINTS), position=[],
                                      velocity=[], effort=list(torques))
        yield '/wheel_speed', ns, NS(header=_hdr(t), name=list(JOINTS), position=[],
                                     velocity=list(omegas), effort=[])
        yield '/velocity', ns, NS(header=_hdr(t), twist=NS(linear=NS(x=v)))
        yield '/imu', ns, NS(header=_hdr(t), linear_acceleration=NS(x=a_x, y=0.0, z=9.81))


PROTOCOL = ({'initial_mass': 800.0}, {'initial_front_axle_distance': 1.455})


# ------------------------------------------------------------------ replay
def test_replay_gives_one_estimate_per_imu_sample_from_the_first():
    res = replay(synthetic_stream(), *PROTOCOL, 'reckf')
    assert res.imu_samples == 400
    # the CG gets the mass of the previous sample, as cg_node live: none at the first
    assert len(res.mass) == 400 and len(res.cg) == 399
    assert res.mass.value[0] == 800.0 and res.cg.t[0] == res.mass.t[1]
    assert res.cg.updated[0] and abs(res.cg.value[0] - 1.455) < 0.05   # one step from a0
    assert res.mass.skipped[0] == 'time_restart' and not res.mass.updated[0]
    assert res.mass.updated.sum() == res.mass_estimator.updates > 300
    # innovation only where an update happened; extra carries the estimator's values
    assert np.all(np.isfinite(res.mass.innovation[res.mass.updated]))
    assert np.all(np.isnan(res.mass.innovation[~res.mass.updated]))
    assert res.cg.innovation.shape == (399, 2)
    assert {'load_front', 'load_rear', 'slip_front', 'slip_rear'} <= set(res.cg.extra)
    force = res.mass.extra['force']         # NaN where the estimator did not report it
    assert force.shape == (400,) and np.isnan(force[0]) and np.isfinite(force[-1])
    assert res.mass.skipped.dtype == object and res.mass.skipped[-1] is None
    assert abs(res.mass.value[-1] - TRUTH['m']) < 0.01 * TRUTH['m']
    assert res.t0 == pytest.approx(T0 - 0.0) and res.t_end == pytest.approx(T0 + 3.99)


def test_replay_equals_driving_the_estimators_by_hand():
    """One code path: replay adds nothing to what a node would do with the messages."""
    msgs = list(synthetic_stream(seconds=2.0))
    res = replay(msgs, *PROTOCOL, 'ckf')
    mass, cg = MassEstimator({**PROTOCOL[0], 'algorithm': 'ckf'}), \
        CGEstimator({**PROTOCOL[1], 'algorithm': 'ckf'})
    fm, fc = MessageFeeder(mass), MessageFeeder(cg)
    m_out, a_out = [], []
    for topic, _, msg in msgs:
        if topic == '/imu':
            e = fm.imu(msg)
            m_out.append(e.value)
            a = fc.imu(msg)                      # cg_node first: the mass reaches it after
            if a is not None:
                a_out.append(a.value)
            cg.add_mass(e.t, e.value)
            cg.add_mass_stddev(e.t, e.stddev)
        elif not topic.startswith('/ground_truth'):
            for f in (fm, fc):
                getattr(f, topic[1:])(msg)
    np.testing.assert_array_equal(res.mass.value, m_out)
    np.testing.assert_array_equal(res.cg.value, a_out)
    assert res.algorithm == 'ckf' and res.mass_estimator.algorithm == 'ckf'
    assert res.cg_estimator.algorithm == 'ckf'


def test_replay_records_truth_in_force_and_scores_it():
    def truth_mass(t):
        return 1270.0 if t < 2.0 else 1370.0
    res = replay(synthetic_stream(truth_mass=truth_mass), *PROTOCOL)
    got = res.truth_at(TRUTH_MASS, res.mass.t)
    np.testing.assert_array_equal(got, np.where(res.mass.t < T0 + 2.0, 1270.0, 1370.0))
    assert np.all(res.truth_at(TRUTH_A, res.cg.t) == TRUTH['a'])
    s = metrics.summarize(res)
    consistency = {k for which in ('mass', 'a') for k in metrics.CONSISTENCY_KEYS[which]}
    assert set(s) == set(metrics.KEYS) | consistency
    assert s['mass_final_error_kg'] == pytest.approx(res.mass.value[-1] - 1370.0)
    assert s['mass_rmse_kg'] == pytest.approx(
        math.sqrt(np.mean((res.mass.value - got) ** 2)))


def test_replay_counts_refused_inputs_and_goes_on():
    def broken():
        count = {}
        for topic, ns, msg in synthetic_stream(seconds=1.0):
            k = count[topic] = count.get(topic, -1) + 1
            if topic == '/wheel_speed' and k % 10 == 5:
                msg.name = ['x', 'y', 'z', 'w']         # joints missing
            if topic == '/velocity' and k % 10 == 7:
                msg.twist.linear.x = float('nan')
            yield topic, ns, msg
    res = replay(broken(), *PROTOCOL)
    assert res.input_errors == 2 * (10 + 10)         # each refused by both feeders
    assert res.mass_estimator.rejected['joint_missing'] == 10
    assert res.cg_estimator.rejected['velocity_non_finite'] == 10
    assert len(res.mass) == 100


def test_replay_handles_estimator_exceptions_as_the_nodes_do():
    """Counted as <input>_exception, no output for that message, the replay goes on."""
    msgs = list(synthetic_stream(seconds=1.0))
    imu_idx = [i for i, (t, _, _) in enumerate(msgs) if t == '/imu']
    topic, ns, bad = msgs[imu_idx[50]]
    msgs[imu_idx[50]] = (topic, ns, NS(header=NS(stamp=None), linear_acceleration=NS(x='?')))
    res = replay(msgs, *PROTOCOL)
    assert res.imu_samples == 100 and len(res.mass) == 99 and len(res.cg) == 98
    assert res.mass_estimator.rejected['imu_exception'] == 1
    assert res.cg_estimator.rejected['imu_exception'] == 1
    assert [f[:2] for f in res.exceptions] == [('mass_node', 'imu'), ('cg_node', 'imu')]


def test_replay_accepts_relative_topic_names_and_ignores_others():
    msgs = [(t.lstrip('/'), ns, m) for t, ns, m in synthetic_stream(seconds=1.0)]
    msgs.insert(3, ('/tf', msgs[3][1], NS()))
    res = replay(msgs, *PROTOCOL)
    assert len(res.mass) == 100 and res.truth[TRUTH_MASS][0].size == 1


def test_replay_with_record_inputs_keeps_raw_signals():
    res = replay(synthetic_stream(seconds=1.0), *PROTOCOL, record_inputs=True)
    assert res.inputs['wheel_torque'].shape == (100, 5)
    assert res.inputs['wheel_speed'].shape == (100, 5)
    assert res.inputs['velocity'].shape == (100, 2)


# ---------------------------------------------------------------- evaluate
@pytest.fixture(scope='module')
def default_runs(tmp_path_factory):
    """evaluate BAG --json for both fixtures (default: both filters)."""
    out = {}
    for name, bag in BAGS.items():
        path = tmp_path_factory.mktemp(name) / 'r.json'
        assert evaluate.main([str(bag), '--json', str(path)]) == 0
        out[name] = json.loads(path.read_text())
    return out


@pytest.mark.parametrize('name', sorted(BAGS))
def test_json_has_every_key_for_both_filters(default_runs, name):
    doc = default_runs[name]
    assert set(doc) == {'bag', 'results'}
    assert doc['bag'].endswith(name)
    assert set(doc['results']) == {'reckf', 'ckf'}
    for alg, res in doc['results'].items():
        # the spec's keys, then the height's scores when the bag has ground_truth/cg_height,
        # then the consistency of each scored estimate
        spec = [k for k in res if k in metrics.KEYS + metrics.HEIGHT_KEYS]
        assert spec in (list(metrics.KEYS), list(metrics.KEYS + metrics.HEIGHT_KEYS))
        assert list(res)[:len(spec)] == spec
        assert {'mass_coverage_2sigma', 'front_axle_distance_final_error_sigma'} <= set(res)
        assert isinstance(res['cg_height_final_m'], float)
        for key in ('mass_rmse_kg', 'mass_final_error_kg', 'front_axle_distance_rmse_m',
                    'front_axle_distance_final_error_m'):
            assert isinstance(res[key], float) and math.isfinite(res[key])
        for key in ('mass_settle_time_s', 'front_axle_distance_settle_time_s'):
            assert res[key] is None or (isinstance(res[key], float) and res[key] >= 0.0)


def test_table_is_printed_beside_the_papers(capsys):
    assert evaluate.main([str(BAGS['acceleration'])]) == 0
    out, err = capsys.readouterr()
    assert 'Table 4' in out and 'paper CKF' in out and 'paper RECKF' in out
    assert '111.20' in out and '76.76' in out and '0.3691' in out and '0.3586' in out
    assert 'm [kg]' in out and 'a [m]' in out
    assert 'm final [kg]' in out and 'a settle [s]' in out
    assert '%|' not in err                 # no progress bar: stderr is not a TTY


def test_progress_bar_only_on_a_tty(monkeypatch, capsys):
    import io
    import sys

    class Tty(io.StringIO):
        def isatty(self):
            return True
    err = Tty()
    monkeypatch.setattr(sys, 'stderr', err)
    assert evaluate.main([str(BAGS['deceleration']), '--algorithm', 'ckf']) == 0
    assert 'msg' in err.getvalue() and '%' in err.getvalue()      # tqdm's bar


def test_table_omits_the_paper_for_other_bags():
    scores = {'reckf': dict.fromkeys(metrics.KEYS, 1.0)}
    text = evaluate.format_table('somewhere/my_drive', scores)
    assert 'paper' not in text and 'RECKF' in text and 'CKF ' not in text
    assert evaluate.paper_test('x/deceleration') == 'deceleration'
    assert evaluate.paper_test('x/acceleration_seed7') == 'acceleration'
    assert evaluate.paper_test('x/my_acceleration') is None


def test_only_the_algorithm_run_is_in_the_json(tmp_path):
    path = tmp_path / 'ckf.json'
    assert evaluate.main([str(BAGS['deceleration']), '--algorithm', 'ckf',
                          '--json', str(path)]) == 0
    assert set(json.loads(path.read_text())['results']) == {'ckf'}


def _reckf(bag, *extra, tmp_path, tag):
    path = tmp_path / f'{tag}.json'
    assert evaluate.main([str(bag), '--algorithm', 'reckf', '--json', str(path), *extra]) == 0
    return json.loads(path.read_text())['results']['reckf']


def test_set_changes_the_result(default_runs, tmp_path):
    base = default_runs['acceleration']['results']['reckf']
    changed = _reckf(BAGS['acceleration'], '--set', 'accel_noise_stddev=0.5',
                     tmp_path=tmp_path, tag='noise')
    assert changed['mass_rmse_kg'] != base['mass_rmse_kg']


@pytest.mark.parametrize('setting, name', [('nonsense=1', 'nonsense'),
                                           ('wheel_radius=-1', 'wheel_radius'),
                                           ('wheel_accel_window=abc', 'wheel_accel_window'),
                                           ('algorithm=ckf', 'algorithm')])
def test_bad_set_is_a_clear_error(capsys, setting, name):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([str(BAGS['acceleration']), '--set', setting])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert name in err and 'error' in err


def test_protocol_overrides_the_params_file(tmp_path):
    """initial_mass = 800 and a0 = wheelbase / 2, whatever the file says; --set wins."""
    doc = yaml.safe_load((BAGS['deceleration'] / 'params.yaml').read_text())
    doc['mass_node']['ros__parameters']['initial_mass'] = 1500.0
    doc['cg_node']['ros__parameters']['initial_front_axle_distance'] = 1.0
    doc['cg_node']['ros__parameters']['wheelbase'] = 3.0
    params = tmp_path / 'p.yaml'
    params.write_text(yaml.safe_dump(doc))
    res = evaluate.evaluate_bag(BAGS['deceleration'], params, ['reckf'])['reckf']
    assert res.mass.value[0] == 800.0
    assert res.cg.value[0] == pytest.approx(1.5)
    sets = protocol.parse_sets(['initial_mass=1270', 'initial_front_axle_distance=1.2'])
    res = evaluate.evaluate_bag(BAGS['deceleration'], params, ['reckf'], sets)['reckf']
    assert res.mass.value[0] == 1270.0 and res.cg.value[0] == pytest.approx(1.2)


def test_one_pass_for_both_filters_equals_separate_runs():
    both = evaluate.evaluate_bag(BAGS['deceleration'], algorithms=['ckf', 'reckf'])
    alone = evaluate.evaluate_bag(BAGS['deceleration'], algorithms=['reckf'])
    np.testing.assert_array_equal(both['reckf'].mass.value, alone['reckf'].mass.value)
    np.testing.assert_array_equal(both['reckf'].cg.value, alone['reckf'].cg.value)
    assert both['ckf'].mass_estimator is not both['reckf'].mass_estimator


def test_parse_sets_reads_yaml_values():
    got = protocol.parse_sets(['robust_bound=.inf', 'wheel_accel_window=7',
                               'mass_process_noise=1e-1'])
    assert got == {'robust_bound': math.inf, 'wheel_accel_window': 7,
                   'mass_process_noise': 0.1}


def test_missing_params_file_is_an_error(tmp_path, capsys):
    bag = tmp_path / 'deceleration'
    shutil.copytree(BAGS['deceleration'], bag)
    (bag / 'params.yaml').unlink()
    with pytest.raises(SystemExit) as exc:
        evaluate.main([str(bag)])
    assert exc.value.code == 2 and 'params' in capsys.readouterr().err
    # an explicit --params works for the same bag (and the paper's Table 5 is matched)
    assert evaluate.main([str(bag), '--algorithm', 'ckf', '--params',
                          str(BAGS['deceleration'] / 'params.yaml')]) == 0
    assert 'Table 5' in capsys.readouterr().out


def test_not_a_bag_is_an_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([str(tmp_path)])
    assert exc.value.code == 2 and 'metadata.yaml' in capsys.readouterr().err
