"""Vehicle values that may be zero (spec), one model per function, tunables in the table."""

import numpy as np
import pytest

from reckf_ros import models, parameters
from reckf_ros.estimators import CGEstimator, MassEstimator
from synthetic import feed

ZERO_OK = ('drag_coefficient', 'frontal_area', 'rolling_resistance')
ZERO_REFUSED = ('wheel_radius', 'wheel_inertia', 'air_density', 'gravity', 'wheelbase',
                'cg_height', 'slip_stiffness_front', 'slip_stiffness_rear')


@pytest.mark.parametrize('name', ZERO_OK)
def test_zero_drag_area_rolling_resistance_accepted(name):
    assert parameters.validate(name, 0.0) is None
    for node in parameters.BOTH:
        assert parameters.resolve(node, {name: 0.0})[name] == 0.0
    assert parameters.validate(name, -0.01) is not None


@pytest.mark.parametrize('name', ZERO_REFUSED)
def test_other_vehicle_values_stay_strictly_positive(name):
    assert parameters.validate(name, 0.0) is not None


def test_estimators_run_on_a_vehicle_without_drag_and_rolling_resistance():
    zero = {k: 0.0 for k in ZERO_OK}
    m, c = MassEstimator({**zero, 'initial_mass': 800.0}), CGEstimator(zero)
    last_m, last_a = feed(mass_est=m, cg_est=c, seconds=4.0)
    assert np.isfinite(last_m.value) and np.isfinite(last_a.value)
    assert m.updates > 300


def test_mass_filter_h_is_the_model_function(monkeypatch):
    """The filter's measurement function calls models.longitudinal_acceleration
    (no inline copy): replaced there, the filter's h changes with it."""
    est = MassEstimator({'drag_coefficient': 0.35, 'rolling_resistance': 0.015})
    X = np.array([[est._m_ref / 1270.0, 0.0], [est._m_ref / 900.0, 0.05]])   # [mu, d]
    p = est.params
    for row, (m, d) in zip(X, ((1270.0, 0.0), (900.0, 0.05))):
        expected = models.longitudinal_acceleration(
            m, 2000.0, 12.0, p['drag_coefficient'], p['frontal_area'], p['air_density'],
            p['rolling_resistance'], p['gravity']) + d
        assert est._models()[1](row[None, :], [2000.0, 12.0])[0, 0] == pytest.approx(expected)
    monkeypatch.setattr(models, 'longitudinal_acceleration_inverse_mass',
                        lambda *a, **k: np.full(2, 42.0))
    assert est._models()[1](X, [2000.0, 12.0])[:, 0].tolist() == [42.0, 42.0 + 0.05]


def test_speed_observer_tunables_come_from_the_table():
    est = CGEstimator({'speed_observer_accel_noise': 0.3, 'speed_observer_bias_drift': 0.02,
                       'speed_observer_bias_stddev': 0.2})
    assert (est.speed.accel_noise, est.speed.bias_drift, est.speed.bias_stddev) == (0.3, 0.02, 0.2)
    est.set_params({'speed_observer_accel_noise': 0.12})
    assert est.speed.accel_noise == 0.12
    est.speed.correct(0.0, 5.0)
    assert est.speed.P[1][1] == pytest.approx(0.2 ** 2)


def test_convergence_rule_is_a_parameter():
    # the filter's own stddev (which the rule reads): without the offset's and the
    # pitch gain's consider terms
    est = MassEstimator({'initial_mass': 800.0, 'converged_min_updates': 5000,
                         'offset_consider_stddev': 0.0, 'pitch_source': 'none',
                         'converged_mass_stddev': 30.0})
    feed(mass_est=est, seconds=8.0)
    assert est.stddev < est.params['converged_mass_stddev'] and not est.converged
    est.set_params({'converged_min_updates': 20})
    assert est.converged
