"""While the vehicle stands a load may change: the published variance grows (issue 16, 3)."""
import math

import numpy as np
import pytest

from reckf_ros.estimators import CGEstimator, MassEstimator

DT = 0.01


def _tight(est, sd_state):
    """The filter converged: its first state's stddev ``sd_state`` (state units)."""
    P = est.filter.P.copy()
    P[0, 0] = sd_state ** 2
    est.filter.P = P


def _stand(est, t0, seconds, moving=False, mass=None):
    """Zero torques at standstill (or rolling at 3 m/s); per sample (t, stddev, value, diag)."""
    out = []
    omega = 3.0 / est.cfg.wheel_radius if moving else 0.0
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        est.add_wheel_torque(t, [0.0] * 4)
        est.add_wheel_speed(t, [omega] * 4)
        if mass is not None:                 # the CG needs the mass and a ground speed
            est.add_mass(t, mass)
            est.add_velocity(t, 3.0 if moving else 0.0)
        e = est.add_imu(t, 0.0)
        out.append((t, e.stddev, e.value, est.diagnostics()[2]))
    return out


def _mass(**params):
    est = MassEstimator({'initial_mass': 1500.0, **params})
    _tight(est, 5.0 / 1500.0)                # mu = 1: sigma_m = 5 kg
    return est


def test_mass_stddev_grows_as_random_walk_while_standing():
    q = 50.0
    est = _mass(standstill_mass_change=q)
    x0 = est.estimate
    rows = _stand(est, 0.0, 10.0)
    t = np.array([r[0] for r in rows])
    sd = np.array([r[1] for r in rows])
    # Eq. S1: 5^2 + (q^2 + mass_process_noise^2) t from the standstill's first sample
    # (the first IMU sample only starts the time)
    expect = np.sqrt(25.0 + (q * q + 0.25) * (t[1:] - t[1]))
    assert np.allclose(sd[1:], expect, rtol=1e-3)
    assert sd[-1] == pytest.approx(q * math.sqrt(10.0), rel=0.01)     # 158 kg after 10 s
    assert all(r[2] == x0 for r in rows)                              # the value is kept
    assert est.estimate == x0
    assert est._stddev_of(est._variance(0, False)) < 6.0              # filter P untouched
    diag = rows[-1][3]
    assert diag['mass_variance'] == 'growing (standstill 10.0 s)'
    assert float(diag['stddev']) == pytest.approx(sd[-1], rel=1e-5)


def test_mass_growth_is_capped_at_the_release_variance():
    est = _mass(standstill_mass_change=200.0)                         # cap after 1.6 s
    rows = _stand(est, 0.0, 10.0)
    sd = np.array([r[1] for r in rows])
    cap = est.params['initial_mass_stddev']
    assert sd.max() == pytest.approx(cap, rel=1e-9)
    assert np.all(sd <= cap * (1 + 1e-9) + 1e-3)                      # + the filter's own q
    assert np.all(sd[t_index(rows, 2.0):] == pytest.approx(cap, rel=1e-4))
    assert rows[-1][3]['mass_variance'].startswith('at release cap (standstill')


def t_index(rows, t):
    return next(i for i, r in enumerate(rows) if r[0] >= t)


def test_counted_standstill_goes_on_at_the_cap_short_stop_drops_the_growth():
    est = _mass()
    _stand(est, 0.0, 10.0)
    after = _stand(est, 10.0, 0.5, moving=True)
    assert est.standstill_releases == 1
    assert after[0][1] == pytest.approx(est.params['initial_mass_stddev'], rel=1e-3)
    assert after[0][3]['mass_variance'] == 'moving'
    est = _mass()
    grown = _stand(est, 0.0, 1.0)[-1][1]
    assert grown > 45.0                                               # 50 kg/sqrt(s) x 1 s
    after = _stand(est, 1.0, 0.5, moving=True)
    assert est.standstill_releases == 0                               # < standstill_min_duration
    assert after[0][1] < 6.0


def test_no_change_configured_keeps_the_filter_stddev():
    est = _mass(standstill_mass_change=0.0)
    rows = _stand(est, 0.0, 10.0)
    assert rows[-1][1] < 6.0
    assert rows[-1][3]['mass_variance'].startswith('constant')


def test_cg_stddev_grows_while_standing():
    q = 0.05
    est = CGEstimator({'standstill_cg_change': q})
    _tight(est, 0.01)
    a0 = est.estimate
    rows = _stand(est, 0.0, 10.0, mass=1500.0)
    rows = [r for r in rows if r[1] is not None]
    t, sd = rows[-1][0], rows[-1][1]
    t_s = t - rows[0][0]
    assert sd == pytest.approx(math.sqrt(0.01 ** 2 + (q * q + 0.002 ** 2) * t_s), rel=1e-3)
    assert est.estimate == a0
    assert rows[-1][3]['front_axle_distance_variance'].startswith('growing')
