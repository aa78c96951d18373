"""The paper's filters as printed (``evaluate --paper``, issue 16 item 2) and the knob rule."""
import json
import math
import pathlib

import numpy as np
import pytest

from reckf_ros import models, parameters
from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.estimators.paper import (PAPER_ROBUST_BOUND_KG, PaperCGEstimator,
                                        PaperMassEstimator)
from reckf_ros.filters import CKF, RECKF
from reckf_ros.offline import evaluate, paper, plots
from synthetic import TRUTH, drive

TOP = pathlib.Path(__file__).resolve().parents[1]
DECEL = TOP / 'bags' / 'deceleration'


def _run(mass_cls=PaperMassEstimator, cg_cls=PaperCGEstimator, seconds=6.0, **params):
    """Both estimators over the synthetic drive from 800 kg and L/2 (the protocol);
    (mass estimates, a estimates, mass estimator, CG estimator)."""
    mp = {'initial_mass': 800.0, **{k: v for k, v in params.items() if k != 'cg'}}
    cp = {'initial_front_axle_distance': 1.455, **params.get('cg', {})}
    if 'algorithm' in mp:
        cp['algorithm'] = mp['algorithm']
    for name in ('cubature_rho',):
        if name in mp:
            cp[name] = mp[name]
    me, ce = mass_cls(mp), cg_cls(cp)
    masses, fronts = [], []
    for t, torques, omegas, v, a_x, _ in drive(seconds=seconds, force=2500.0):
        for e in (me, ce):
            e.add_wheel_torque(t, torques)
            e.add_wheel_speed(t, omegas)
            e.add_velocity(t, v)
        masses.append(me.add_imu(t, a_x).value)
        ce.add_mass(t, me.estimate)
        out = ce.add_imu(t, a_x)
        if out is not None:
            fronts.append(out.value)
    return np.array(masses), np.array(fronts), me, ce


# ------------------------------------------------------------ the model
@pytest.mark.parametrize('algorithm, cls', [('reckf', RECKF), ('ckf', CKF)])
def test_paper_filters_are_the_cubature_filters_on_the_papers_states(algorithm, cls):
    _, _, me, ce = _run(algorithm=algorithm, seconds=1.0)
    assert type(me.filter) is cls and type(ce.filter) is cls
    assert me.filter.n == 1 and me.filter.m == 1           # x = [m], z = [a_x]
    assert ce.filter.n == 1 and ce.filter.m == 2           # x = [a], z = [F_zf, F_zr]
    if cls is RECKF:
        assert me.filter.inflation_cap is None and ce.filter.inflation_cap is None
        assert me.filter.r == PAPER_ROBUST_BOUND_KG        # robust_bound .inf -> the paper's
        assert ce.filter.r == parameters.PARAMS['cg_robust_bound'].default
        assert me.filter.rho == 1.5 and len(me.filter.points) == 3   # 2^n + 1 points


def test_paper_mass_measurement_is_eq3_nonlinear_in_m():
    me = PaperMassEstimator({'initial_mass': 800.0})
    _, hx = me._models()
    X = np.array([[800.0], [1270.0], [2000.0]])
    u = np.array([3000.0, 12.0])
    c = me.cfg
    expect = [(3000.0 - models.drag_force(12.0, c.drag_coefficient, c.frontal_area,
                                          c.air_density)) / m - c.gravity * c.rolling_resistance
              for m in X[:, 0]]
    np.testing.assert_allclose(hx(X, u)[:, 0], expect, rtol=1e-14)
    assert me._linear_model() is None


@pytest.mark.parametrize('algorithm', ['reckf', 'ckf'])
def test_paper_mode_converges_on_its_own_model(algorithm):
    masses, fronts, me, ce = _run(algorithm=algorithm)
    assert abs(masses[-1] - TRUTH['m']) < 0.03 * TRUTH['m']
    assert abs(fronts[-1] - TRUTH['a']) < 0.1
    assert ce.filter.n == 1 and ce.height == ce.cfg.cg_height      # h known, as in the paper
    assert me.updates > 400 and ce.updates > 100


def test_the_cg_filter_takes_the_paper_mode_mass():
    _, _, me, ce = _run(seconds=2.0)
    assert ce.mass == me.estimate


# ----------------------------------------------------------- the knobs act
def test_cubature_rho_changes_the_paper_mode_output():
    """Fails if rho is ignored: the embedded rule runs on the nonlinear h."""
    base, base_a, *_ = _run(cubature_rho=1.5)
    other, other_a, *_ = _run(cubature_rho=6.0)
    assert np.max(np.abs(base - other)) > 1.0              # kg
    assert np.max(np.abs(base_a - other_a)) > 1e-4         # through the dual mass


def test_cubature_rho_has_no_effect_in_the_production_estimators():
    """What the evaluate warning says: the production h is linear, f a random walk."""
    base, base_a, *_ = _run(MassEstimator, CGEstimator, seconds=3.0, cubature_rho=1.5)
    other, other_a, *_ = _run(MassEstimator, CGEstimator, seconds=3.0, cubature_rho=6.0)
    np.testing.assert_array_equal(base, other)
    np.testing.assert_array_equal(base_a, other_a)


def test_eq27_acts_in_the_paper_mode_reckf():
    """RECKF differs from CKF, and the robust term itself moves the estimate and
    inflates the covariance (Eq. 27: P^-1 less r^-2)."""
    robust, robust_a, me_r, ce_r = _run(seconds=3.0, robust_bound=300.0)
    plain, plain_a, me_p, ce_p = _run(seconds=3.0, robust_bound=1e12)   # r -> inf: embedded CKF
    ckf, ckf_a, *_ = _run(seconds=3.0, algorithm='ckf')
    assert np.max(np.abs(robust - plain)) > 0.1
    assert np.max(np.abs(robust - ckf)) > 0.1
    assert me_r.stddev > me_p.stddev * 1.01
    assert np.max(np.abs(robust_a - ckf_a)) > 1e-4           # the CG's r = 1 m acts
    _, _, _, ce_inf = _run(seconds=3.0, robust_bound=300.0, cg={'cg_robust_bound': math.inf})
    assert ce_r.stddev > ce_inf.stddev


# ------------------------------------------------------------ knob rule
def _params(**mass):
    mp = parameters.resolve(parameters.MASS, mass)
    cp = parameters.resolve(parameters.CG, {k: v for k, v in mass.items()
                                            if parameters.CG in parameters.PARAMS[k].nodes})
    return mp, cp


def test_knob_notes_report_rho_without_paper():
    mp, cp = _params(cubature_rho=3.0)
    notes = paper.knob_notes(mp, cp, False, ('ckf', 'reckf'))
    assert len(notes) == 1
    assert notes[0].startswith('cubature_rho: no effect in the production estimators')
    assert 'acts in --paper' in notes[0]
    assert 'acts in the paper-mode RECKF' in paper.knob_notes(mp, cp, True, ('reckf',))[0]
    assert 'none in the paper-mode CKF' in paper.knob_notes(mp, cp, True, ('ckf',))[0]


def test_knob_notes_silent_at_the_defaults():
    mp, cp = _params()
    assert paper.knob_notes(mp, cp, False, ('ckf', 'reckf')) == []
    assert paper.knob_notes(mp, cp, True, ('ckf', 'reckf')) == []


def test_knob_notes_report_production_knobs_in_paper_mode():
    mp, cp = _params(robust_inflation_cap=0.9, robust_huber_k=3.0)
    notes = paper.knob_notes(mp, cp, True, ('ckf', 'reckf'))
    assert any(n.startswith('robust_inflation_cap: no effect in the paper-mode') for n in notes)
    assert any(n.startswith('robust_huber_k: no effect in the paper-mode') for n in notes)
    assert paper.knob_notes(mp, cp, False, ('ckf', 'reckf')) == []   # they act there


def test_settings_say_where_r_comes_from():
    mp, cp = _params()
    s = paper.settings(mp, cp)
    assert s['robust_bound_kg'] == PAPER_ROBUST_BOUND_KG
    assert s['robust_bound_source'] == 'paper default'
    assert 'paper default' in paper.describe(s)
    mp, cp = _params(robust_bound=400.0)
    assert paper.settings(mp, cp)['robust_bound_kg'] == 400.0
    assert PaperMassEstimator(mp).filter.r == 400.0


def test_json_without_paper_is_unchanged_and_with_it_carries_the_paper_runs():
    keys = dict.fromkeys(evaluate.metrics.KEYS, 1.0)
    scores = {'ckf': keys, 'reckf': keys}
    assert set(evaluate.to_json('b', scores)) == {'bag', 'results'}
    assert list(evaluate.to_json('b', scores)['results']) == ['reckf', 'ckf']
    scores.update(paper_reckf=keys, paper_ckf=keys)
    out = evaluate.to_json('b', scores, {'cubature_rho': 1.5})
    assert list(out['results']) == ['reckf', 'ckf', 'paper_reckf', 'paper_ckf']
    assert out['paper_mode'] == {'cubature_rho': 1.5}


def test_plots_draw_the_paper_traces_after_the_production_ones():
    class R:
        mass = [0.0]
    results = {k: R() for k in ('paper_reckf', 'reckf', 'ckf', 'paper_ckf')}
    assert [a for a, _ in plots._traces(results, 'mass')] == list(plots.ORDER)
    assert all(k in plots.COLORS and k in plots.NAMES for k in plots.ORDER)


# ----------------------------------------------------------- the command
@pytest.mark.slow
def test_evaluate_warns_when_rho_cannot_act(capsys):
    assert evaluate.main([str(DECEL), '--algorithm', 'ckf', '--set', 'cubature_rho=3']) == 0
    err = capsys.readouterr().err
    assert 'cubature_rho: no effect in the production estimators' in err
    assert evaluate.main([str(DECEL), '--algorithm', 'ckf']) == 0
    assert 'cubature_rho' not in capsys.readouterr().err


@pytest.mark.slow
def test_evaluate_paper_prints_the_comparison_and_the_json_carries_it(tmp_path, capsys):
    path = tmp_path / 'p.json'
    assert evaluate.main([str(DECEL), '--paper', '--json', str(path)]) == 0
    out = capsys.readouterr().out
    for label in ('paper-mode RECKF', 'paper-mode CKF', 'production RECKF', 'production CKF',
                  'published RECKF'):
        assert label in out
    doc = json.loads(path.read_text())
    assert set(doc['results']) == {'reckf', 'ckf', 'paper_reckf', 'paper_ckf'}
    assert doc['paper_mode']['robust_bound_kg'] == PAPER_ROBUST_BOUND_KG
    res = doc['results']
    assert res['paper_reckf']['mass_rmse_kg'] != res['paper_ckf']['mass_rmse_kg']
    # the production runs are the same numbers with or without --paper
    alone = tmp_path / 'alone.json'
    assert evaluate.main([str(DECEL), '--json', str(alone)]) == 0
    assert json.loads(alone.read_text())['results'] == {k: res[k] for k in ('reckf', 'ckf')}
