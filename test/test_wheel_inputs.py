"""WheelInputs: one object for both estimators of a replay, the same numbers as two."""
import copy
import math
import pathlib

import numpy as np
import pytest

from reckf_ros.offline.bag_io import read_decoded
from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.estimators.wheels import WheelInputs
from reckf_ros.offline.protocol import build_params
from reckf_ros.offline.replay import TOPICS, Replay

TOP = pathlib.Path(__file__).resolve().parents[1]
BAG = TOP / 'bags' / 'acceleration'


@pytest.fixture(scope='module')
def messages():
    return [(topic, t_ns, m) for topic, _ty, t_ns, m in read_decoded(BAG, list(TOPICS))]


def _run(messages, shared: bool, during=None, mass_sets=None):
    """The replay's traces (shared wheel inputs or one per estimator); ``during(replay, k)``
    runs before message k."""
    mp, cp = build_params(BAG / 'params.yaml')
    mp.update(mass_sets or {})
    r = Replay(mp, cp)
    if not shared:
        r.cg_estimator.wheels = WheelInputs(r.cg_estimator.cfg)
    assert (r.cg_estimator.wheels is r.mass_estimator.wheels) == shared
    for k, item in enumerate(messages):
        if during is not None:
            during(r, k)
        r.feed(*item)
    res = r.finish()
    return r, res


def _same(a, b):
    for tr_a, tr_b in ((a.mass, b.mass), (a.cg, b.cg)):
        for col in ('t', 'value', 'stddev', 'innovation', 'height'):
            np.testing.assert_array_equal(getattr(tr_a, col), getattr(tr_b, col))
        assert list(tr_a.skipped) == list(tr_b.skipped)
    for ea, eb in ((a.mass_estimator, b.mass_estimator), (a.cg_estimator, b.cg_estimator)):
        assert ea.diagnostics() == eb.diagnostics()


@pytest.mark.slow
def test_a_replay_shares_the_wheel_inputs_and_gets_the_numbers_of_two(messages):
    r_shared, shared = _run(messages, shared=True)
    assert r_shared.mass_estimator.wheels.users == 2
    _, alone = _run(messages, shared=False)
    _same(shared, alone)
    assert shared.mass.updated.sum() > 1000 and shared.cg.updated.sum() > 500


def test_no_sharing_when_the_estimators_condition_the_wheels_differently():
    mp, cp = build_params(BAG / 'params.yaml')
    cp['wheel_accel_window'] = mp['wheel_accel_window'] + 2
    r = Replay(mp, cp)
    assert r.cg_estimator.wheels is not r.mass_estimator.wheels
    assert r.cg_estimator.wheels.slope.window == mp['wheel_accel_window'] + 2


def test_an_estimator_that_resets_leaves_the_shared_wheel_inputs(messages):
    # mass_node's ~/reset halfway: its wheel state restarts, the CG's must not
    def reset_mass(r, k):
        if k == len(messages) // 2:
            r.mass_estimator.reset()
    r, shared = _run(messages, True, reset_mass)
    assert r.cg_estimator.wheels is not r.mass_estimator.wheels
    assert r.cg_estimator.wheels.users == r.mass_estimator.wheels.users == 1
    _, alone = _run(messages, False, reset_mass)
    _same(shared, alone)


def test_a_parameter_change_of_one_estimator_leaves_the_shared_wheel_inputs(messages):
    def widen(r, k):
        if k == len(messages) // 3:
            r.mass_estimator.set_params({'wheel_accel_window': 9})
    r, shared = _run(messages, True, widen)
    assert r.mass_estimator.wheels.slope.window == 9
    assert r.cg_estimator.wheels.slope.window == 5
    _, alone = _run(messages, False, widen)
    _same(shared, alone)


def test_refused_wheel_messages_count_for_both_estimators(messages):
    broken = []
    for k, (topic, ns, msg) in enumerate(messages):
        if topic == '/wheel_torque' and k % 97 == 0:
            msg = copy.copy(msg)
            msg.effort = (*msg.effort[:2], math.nan, *msg.effort[3:])
        broken.append((topic, ns, msg))
    _, shared = _run(broken, True)
    _, alone = _run(broken, False)
    _same(shared, alone)
    for est in (shared.mass_estimator, shared.cg_estimator):
        assert est.rejected['effort_non_finite'] > 5
    assert shared.input_errors == alone.input_errors > 10


def test_tyre_forces_are_computed_once_per_sample():
    est_m, est_c = MassEstimator(), CGEstimator()
    assert est_c.share_wheels_with(est_m)
    for k in range(10):
        est_m.add_wheel_torque(0.01 * k, [100.0] * 4)
        est_m.add_wheel_speed(0.01 * k, [30.0 + 0.01 * k] * 4)
    first = est_m._tyre_forces(0.095)
    assert est_c._tyre_forces(0.095) is first
    assert est_c._tyre_forces(0.096) is not first
    est_m.add_wheel_torque(0.1, [120.0] * 4)
    assert est_m._tyre_forces(0.096) != first
    # a new sample invalidates the kept forces, even at the same IMU stamp
    assert est_c._tyre_forces(0.095) != first
    at_95 = est_c._tyre_forces(0.095)
    est_m.add_wheel_speed(0.1, [31.0] * 4)
    assert est_c._tyre_forces(0.095) != at_95
    est_m.wheels.restart()
    assert est_c._tyre_forces(0.095) is None


def test_sharing_only_before_the_first_wheel_sample():
    est_m, est_c = MassEstimator(), CGEstimator()
    est_m.add_wheel_torque(0.0, [1.0] * 4)
    assert not est_c.share_wheels_with(est_m)
    assert est_c.wheels is not est_m.wheels
