"""The typed configs generated from the table, and what a parameter change rebuilds."""
import dataclasses
import pathlib
import re

import pytest

from reckf_ros import parameters as P
from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.estimators.wheels import WheelInputs
from reckf_ros.offline.protocol import parse_sets
from synthetic import feed

TOP = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.parametrize('node', P.BOTH)
def test_config_has_every_parameter_of_the_node_typed_and_frozen(node):
    cls = P.config_class(node)
    assert cls is P.config_class(node=node)          # one class per node
    fields = {f.name: f.type for f in dataclasses.fields(cls)}
    assert list(fields) == P.names_for(node)
    cfg = P.config(cls, P.resolve(node))
    for name, value in P.defaults(node).items():
        assert getattr(cfg, name) == (tuple(value) if isinstance(value, list) else value)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.wheel_radius = 0.3


def test_the_rebuild_flags_are_the_hand_lists_they_replace():
    flagged = {flag: {p.name for p in P.PARAMS.values() if p.rebuild & flag}
               for flag in (P.FILTER, P.WHEELS, P.TYRE)}
    assert flagged[P.FILTER] == {
        'algorithm', 'cubature_rho',
        # added since: the filters' measurement models hold them (Eq. 3, Eq. 4-5)
        'drag_coefficient', 'frontal_area', 'air_density', 'rolling_resistance', 'gravity',
        'wheelbase', 'cg_height'}
    assert flagged[P.WHEELS] == {
        'wheel_accel_window', 'spike_threshold', 'spike_smoothing', 'spike_max_run',
        'spike_common_channels', 'torque_spike_floor', 'wheel_speed_spike_floor',
        'max_time_jump', 'wheel_radius', 'wheel_inertia', 'wheel_joints',
        'filter_rate'}     # added since: the wheel samples reach the estimator per period
    assert flagged[P.TYRE] == {
        'wheel_radius', 'radius_prior_stddev', 'radius_process_noise', 'radius_band',
        'stiffness_scale_stddev', 'stiffness_scale_process_noise', 'stiffness_scale_band',
        'calibration_gate', 'tyre_friction', 'tyre_friction_stddev',
        'tyre_friction_process_noise', 'tyre_friction_band'}


def test_no_estimator_looks_a_parameter_up_by_name():
    pattern = re.compile(r"""\b(params|p|c|cfg)(\[|\.get\()['"]""")
    for path in sorted((TOP / 'reckf_ros' / 'estimators').glob('*.py')):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            assert not pattern.search(line), f'{path.name}:{n}: {line.strip()}'


def test_a_filter_parameter_rebuilds_the_filter_keeping_the_estimate():
    est = MassEstimator({'initial_mass': 1000.0})
    before = est.filter
    est.set_params({'accel_noise_stddev': 0.2})
    assert est.filter is before and est.cfg.accel_noise_stddev == 0.2
    est.set_params({'cubature_rho': 2.0})
    assert est.filter is not before
    assert est.estimate == pytest.approx(1000.0) and est.cfg.cubature_rho == 2.0
    assert est.params['cubature_rho'] == 2.0


def test_a_tyre_parameter_restarts_the_calibrators_and_no_other_does():
    est = CGEstimator()
    cals = est.tyres.calibrators
    est.set_params({'radius_min_speed': 4.0, 'free_slip_uncertainty': 0.25})
    assert est.tyres.calibrators is cals
    assert est.tyres.cfg.radius_min_speed == 4.0 and est.tyres.cfg.free_slip_uncertainty == 0.25
    est.set_params({'radius_band': 0.1})
    assert est.tyres.calibrators is not cals and est.radius[0].band == 0.1


def test_wheel_inputs_are_shared_only_under_equal_conditioning():
    a, b = MassEstimator(), CGEstimator()
    assert WheelInputs(a.cfg).same_conditioning(b.cfg)
    other = CGEstimator({'min_speed': 1.0})               # not a WHEELS parameter
    assert a.wheels.same_conditioning(other.cfg)
    assert not a.wheels.same_conditioning(CGEstimator({'wheel_inertia': 1.5}).cfg)
    assert a.share_wheels_with(b) and a.wheels is b.wheels


def test_the_pitch_observers_keep_their_state_across_a_parameter_change():
    est = MassEstimator()
    kin = est.kinematics
    kin.propagate(0.0, 0.1, 0.0)
    kin.correct(0.0, 10.0)
    kin.propagate(0.01, 0.1, 0.5)
    kin.correct(0.01, 10.01)
    state = (kin.v, kin.c, kin.kappa, kin.p, [row[:] for row in kin.P], kin.updates)
    est.gyro.step(0.0, 0.001, 0.0)
    est.gyro.step(0.01, 0.002, 0.5)
    gyro = (list(est.gyro.x), est.gyro.P.tolist(), est.gyro.psi, est.gyro.updates)
    est.set_params({'pitch_lag': 0.2, 'gyro_noise_stddev': 0.004})
    assert est.kinematics is not kin and est.kinematics.pitch_lag == 0.2
    k = est.kinematics
    assert (k.v, k.c, k.kappa, k.p, k.P, k.updates) == state
    assert est.gyro.gyro_noise == 0.004
    g = est.gyro
    assert (list(g.x), g.P.tolist(), g.psi, g.updates) == gyro
    assert g.pitch_lag == 0.2


def test_the_constants_moved_into_the_table_keep_their_values():
    assert P.PARAMS['free_slip_uncertainty'].default == 0.5
    assert P.PARAMS['standstill_offset_gap'].default == 0.5
    # evaluate --set takes them as every other table entry
    assert parse_sets(['free_slip_uncertainty=0.3', 'standstill_offset_gap=1']) == {
        'free_slip_uncertainty': 0.3, 'standstill_offset_gap': 1.0}
    with pytest.raises(ValueError):
        P.coerce('free_slip_uncertainty', -1.0)


@pytest.mark.parametrize('cls, change', [
    (MassEstimator, {'drag_coefficient': 0.6}),
    (MassEstimator, {'rolling_resistance': 0.02}),
    (MassEstimator, {'gravity': 9.7}),
    (CGEstimator, {'wheelbase': 3.0}),
    (CGEstimator, {'cg_height': 0.6, 'cg_height_stddev': 0.0}),
])
def test_a_vehicle_parameter_set_live_reaches_the_filters_model(cls, change):
    # built with the value, or set to it before the first sample: the same trace
    built = cls(change)
    changed = cls({})
    changed.set_params(change)
    traces = []
    for est in (built, changed):
        kw = dict(mass_est=est) if cls is MassEstimator else dict(cg_est=est)
        feed(seconds=3.0, **kw)
        traces.append((est.estimate, est.stddev))
    assert traces[0] == traces[1]
