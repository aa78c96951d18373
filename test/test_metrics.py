"""The spec's metrics against hand-computed cases, and the truth 'in force at that time'."""
import math

import numpy as np
import pytest

from reckf_ros.offline import metrics
from reckf_ros.offline.replay import truth_at


def test_rmse_hand_computed():
    assert metrics.rmse([1.0, 2.0, 3.0], [1.0, 1.0, 1.0]) == pytest.approx(math.sqrt(5.0 / 3.0))
    assert metrics.rmse([1270.0] * 4, [1270.0] * 4) == 0.0
    # transient included: 800 -> 1270 in one step, then exact
    assert metrics.rmse([800.0, 1270.0, 1270.0, 1270.0], [1270.0] * 4) == pytest.approx(235.0)


def test_rmse_and_final_error_without_estimates_are_none():
    assert metrics.rmse([], []) is None
    assert metrics.final_error([], []) is None
    assert metrics.settle_time([], [], [], 0.0, abs_tol=0.05) is None


def test_length_mismatch_is_an_error():
    with pytest.raises(ValueError):
        metrics.rmse([1.0, 2.0], [1.0])
    with pytest.raises(ValueError):
        metrics.settle_time([0.0], [1.0, 2.0], [1.0, 2.0], 0.0, abs_tol=1.0)
    with pytest.raises(ValueError):
        metrics.settle_time([0.0], [1.0], [1.0], 0.0)      # no tolerance given


def test_final_error_is_signed_last_minus_truth():
    assert metrics.final_error([800.0, 1262.0], [1270.0, 1270.0]) == pytest.approx(-8.0)
    assert metrics.final_error([1.2, 1.1], [1.0, 1.015]) == pytest.approx(0.085)


T = [10.0, 10.5, 11.0, 11.5, 12.0]
TRUTH = [1000.0] * 5


def test_settle_never_is_none():
    # last estimate outside the band: it never stays inside to the end
    assert metrics.settle_time(T, [1000, 1000, 1000, 1000, 1030], TRUTH, 10.0,
                               rel_tol=0.02) is None
    assert metrics.settle_time(T, [800] * 5, TRUTH, 10.0, rel_tol=0.02) is None


def test_settled_from_the_start_is_zero():
    assert metrics.settle_time(T, [1000, 1010, 990, 1019, 1000], TRUTH, 10.0,
                               rel_tol=0.02) == 0.0


def test_settled_from_the_first_estimate_counts_from_the_first_message():
    # the bag's first message 0.25 s before the first estimate
    assert metrics.settle_time(T, [1000] * 5, TRUTH, 9.75, rel_tol=0.02) == pytest.approx(0.25)


def test_settle_time_is_the_first_estimate_of_the_last_run_inside():
    est = [800, 1100, 1000, 1000, 1000]
    assert metrics.settle_time(T, est, TRUTH, 10.0, rel_tol=0.02) == pytest.approx(1.0)
    # leaving the band again restarts the count
    est = [1000, 1000, 1000, 900, 1000]
    assert metrics.settle_time(T, est, TRUTH, 10.0, rel_tol=0.02) == pytest.approx(2.0)


def test_settle_band_is_inclusive_and_relative_to_the_truth_in_force():
    # 2 % of 1000 is exactly 20 kg: on the boundary counts as inside
    assert metrics.settle_time(T, [1020, 980, 1020, 980, 1020], TRUTH, 10.0,
                               rel_tol=0.02) == 0.0
    # truth changes to 2000 at 11.0: 1030 is fine before, 2030 fine after (2 % of 2000 = 40)
    truth = [1000, 1000, 2000, 2000, 2000]
    assert metrics.settle_time(T, [1030, 1000, 2030, 2030, 2030], truth, 10.0,
                               rel_tol=0.02) == pytest.approx(0.5)


def test_settle_absolute_band_for_a():
    truth = [1.015] * 5
    est = [1.455, 1.2, 1.06, 1.0, 1.02]      # |err| 0.44, 0.185, 0.045, 0.015, 0.005
    assert metrics.settle_time(T, est, truth, 10.0, abs_tol=0.05) == pytest.approx(1.0)


def test_nan_estimate_counts_as_outside():
    est = [1000, 1000, float('nan'), 1000, 1000]
    assert metrics.settle_time(T, est, TRUTH, 10.0, rel_tol=0.02) == pytest.approx(1.5)


def test_truth_in_force_is_the_last_sample_at_or_before():
    tt, vv = [1.0, 2.0, 3.0], [10.0, 20.0, 30.0]
    got = truth_at(tt, vv, [0.0, 0.999, 1.0, 1.5, 2.0, 2.999, 3.0, 99.0])
    # before the first sample: the first one
    np.testing.assert_array_equal(got, [10, 10, 10, 10, 20, 20, 30, 30])
    assert np.all(np.isnan(truth_at([], [], [1.0, 2.0])))


def test_keys_are_the_specs():
    assert metrics.KEYS == (
        'mass_rmse_kg', 'mass_final_error_kg', 'mass_settle_time_s',
        'front_axle_distance_rmse_m', 'front_axle_distance_final_error_m',
        'front_axle_distance_settle_time_s', 'cg_height_final_m')
    assert metrics.HEIGHT_KEYS == ('cg_height_rmse_m', 'cg_height_final_error_m')


def test_coverage_counts_the_truth_within_two_sigma_after_the_warm_up():
    t = np.arange(10.0)
    truth = np.zeros(10)
    est = np.array([9.0] * 5 + [0.5, 1.5, 2.5, -3.0, 0.0])   # first 5 s: not counted
    sd = np.ones(10)
    assert metrics.coverage(t, est, sd, truth, t0=0.0, warmup=5.0) == pytest.approx(3 / 5)
    assert metrics.coverage(t, est, sd, truth, t0=0.0, warmup=20.0) is None


def test_final_error_sigma():
    assert metrics.final_error_sigma([1.0, 3.0], [1.0, 0.5], [0.0, 2.0]) == pytest.approx(2.0)
    assert metrics.final_error_sigma([1.0], [0.0], [0.0]) is None
    assert metrics.final_error_sigma([], [], []) is None


def test_stddev_over_rms_is_the_bands_width_for_the_error_it_has():
    t = np.arange(10.0)
    truth = np.zeros(10)
    est = np.array([50.0] * 5 + [1.0, -1.0, 1.0, -1.0, 1.0])   # first 5 s: not counted
    sd = np.array([1.0] * 5 + [3.0, 4.0, 3.0, 4.0, 3.0])
    want = math.sqrt((3 * 9.0 + 2 * 16.0) / 5) / 1.0
    assert metrics.stddev_over_rms(t, est, sd, truth, t0=0.0, warmup=5.0) == pytest.approx(want)
    assert metrics.stddev_over_rms(t, est, sd, truth, t0=0.0, warmup=20.0) is None
    assert metrics.stddev_over_rms(t, truth, sd, truth, t0=0.0) is None       # no error
