"""The CG figures of docs/validation.md on the fixtures, pinned (fast: one evaluate pass each).

Final error of a (RECKF, evaluation protocol) with the vehicle data exact, the
wheel radius +2 % (lever and rolling radius), both slip stiffnesses -20 %;
a change that costs accuracy fails. Tolerance 2 mm on the magnitude.
"""
from pathlib import Path

import pytest

from reckf_ros.offline import evaluate, metrics

pytestmark = pytest.mark.slow        # the fixture bags through the CG estimator

BAGS = Path(__file__).resolve().parents[1] / 'bags'
MIS_SET = {
    'exact': {},
    'radius+2%': {'wheel_radius': 0.3162},
    'stiffness-20%': {'slip_stiffness_front': 22.4, 'slip_stiffness_rear': 22.4},
}
#: (bag, case) -> final error of a, m (docs/validation.md, 'CG with tyres known only roughly')
PINNED = {
    ('acceleration', 'exact'): +0.0062, ('deceleration', 'exact'): +0.0075,
    ('acceleration', 'radius+2%'): +0.3368, ('deceleration', 'radius+2%'): +0.0075,
    ('acceleration', 'stiffness-20%'): +0.1395, ('deceleration', 'stiffness-20%'): +0.0006,
}


def _run(bag, case):
    return evaluate.evaluate_bag(BAGS / bag, algorithms=('reckf',), sets=MIS_SET[case])['reckf']


@pytest.mark.parametrize('bag,case', sorted(PINNED))
def test_final_a_pinned(bag, case):
    res = _run(bag, case)
    err = metrics.summarize(res)['front_axle_distance_final_error_m']
    assert abs(err) <= abs(PINNED[bag, case]) + 0.002, err


def test_deceleration_learns_the_radius_in_its_coasting_second():
    """Configured 2 % large, the 1 s of coasting at 80 km/h gives the true 0.31 m."""
    cg = _run('deceleration', 'radius+2%').cg_estimator
    for r in cg.rolling_radius:
        assert r == pytest.approx(0.31, rel=5e-4)
    assert min(r.updates for r in cg.radius) > 80


def test_acceleration_never_rolls_freely_so_nothing_is_learned():
    """The 12 s launch never coasts: the radius keeps its prior, and with it the
    slips are too uncertain for the stiffness scale (docs/validation.md)."""
    cg = _run('acceleration', 'radius+2%').cg_estimator
    assert all(r.updates == 0 for r in cg.radius)
    assert cg.stiffness.updates == 0


def test_no_stiffness_scale_from_a_pedal_ramp():
    """The brake ramp of the deceleration run passes the stiffness window in
    ~0.1 s; it is no steady sample (without the steadiness check: c = 1.09
    from 14 ramp samples)."""
    cg = _run('deceleration', 'exact').cg_estimator
    assert cg.stiffness.updates == 0 and cg.stiffness_scale == 1.0


def test_deceleration_learns_the_tyre_curve_bend():
    """Exact data: the braking slips (-0.014 / -0.020) leave the linear window and
    the bend is learned: mu 0.92, the rational curve's match of the simulator's
    magic formula (D = 1, C = 1.65: 0.93, tyre.py)."""
    cg = _run('deceleration', 'exact').cg_estimator
    assert cg.friction.updates > 200
    assert cg.tyre_friction == pytest.approx(0.93, abs=0.03)
