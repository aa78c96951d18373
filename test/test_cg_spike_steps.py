"""A genuine step held as a spike run (spike_max_run samples) must cost the CG nothing.

The synthetic drives of test/cg_drive.py step the ground force: torque, wheel
speeds and the accelerometer all step at once, and the spike check holds each
for ``spike_max_run`` samples before taking the new level. Two mechanisms
keep this from reaching the CG (each test fails without its one):

- SpikeFilter ends a run on a ramp as a new trend, not a level with slope 0
  (a wheel speed accelerating at 10 rad/s^2 moves 0.1 rad/s a sample, five
  times the 0.02 rad/s floor: with slope 0 the filter replaced 3 of every 4
  samples of the ramp from then on);
- CGEstimator adds to its speed observer the speed the replaced IMU samples
  withheld (3 samples of a 3 m/s^2 step: 0.09 m/s, a slip error of 0.006).
"""
import numpy as np
import pytest

from cg_drive import MIXED, PROTOCOL, drive, run
from synthetic import segments
from reckf_ros.estimators import CGEstimator
from reckf_ros.signals import SpikeFilter

OFF = {'stiffness_scale_stddev': 0.0, 'radius_prior_stddev': 0.0}


def test_a_step_on_a_ramp_is_followed_as_a_trend():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 4.0, 0.01)
    ramp = 40.0 + 10.0 * t + np.where(t >= 2.0, 0.5, 0.0) + rng.normal(size=t.size) * 0.002
    f = SpikeFilter(8.0, 0.02, max_run=3)
    flags = np.array([f.filter([v])[1][0] for v in ramp])
    assert flags[:190].sum() == 0
    assert flags.sum() <= 3                  # the step's run only, never the ramp after it


@pytest.mark.slow
def test_speed_withheld_by_an_imu_run_is_restored():
    """Once a run ends as a step, the observer's speed is what it would be had
    the accelerometer not been checked for spikes at all (spike_threshold
    1000 robust sigmas: nothing flagged): the same one-sample hold, no 0.1 m/s
    left behind."""
    force, seconds = segments(*MIXED)
    samples = list(drive(force, seconds, front_share=lambda t: 0.2))
    runs = {'spike_max_run': 3}                     # runs of up to three held samples
    est = CGEstimator({**PROTOCOL, **OFF, **runs})
    unchecked = CGEstimator({**PROTOCOL, **OFF, **runs, 'spike_threshold': 1000.0})
    gap, held = [], 0
    for sample in samples:
        run(est, [sample])
        run(unchecked, [sample])
        if est.rejected['imu_spike'] > held:         # inside a run: not yet restored
            held = est.rejected['imu_spike']
        elif est.speed.v is not None:
            gap.append(est.speed.v - unchecked.speed.v)
    assert unchecked.rejected['imu_spike'] == 0
    assert est.rejected['imu_spike'] >= 3 * 7          # every step held 3 samples
    # (the ground-speed corrections during the run already took up to 10 %
    # of its 0.1 m/s; without the restoration the gap is 0.1 m/s)
    assert np.max(np.abs(gap)) < 0.02
    assert abs(est.estimate - samples[-1][-1]['a']) < 0.007
