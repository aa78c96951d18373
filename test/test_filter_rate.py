"""filter_rate: inputs averaged over each period, one update per period."""
import numpy as np
import pytest

from reckf_ros.nodes.averaging import PeriodAverager
from reckf_ros.offline.bag_io import bag_messages
from reckf_ros.offline.protocol import build_params
from reckf_ros.offline.replay import replay

from conftest import BAGS


def test_at_the_input_rate_every_sample_closes_its_own_period_unchanged():
    avg = PeriodAverager(100.0)
    t0 = 1_700_000_000.0
    for k in range(50):
        t = t0 + k * 0.01
        avg.add('wheel_speed', t + 0.003, [k, -k])
        assert avg.add_imu(t + 0.01, [0.1 * k])
        assert avg.take('wheel_speed') == (t + 0.003, [k, -k])
        assert avg.take('imu') == (t + 0.01, [0.1 * k])


def test_ten_samples_per_period_give_their_means_at_the_mean_stamp():
    avg = PeriodAverager(100.0)
    closed = []
    for k in range(100):                        # 1 kHz for 0.1 s
        t = 10.0 + k * 0.001
        avg.add('wheel_torque', t, [float(k), 2.0 * k])
        if avg.add_imu(t, [float(k)]):
            closed.append((avg.take('imu'), avg.take('wheel_torque')))
    assert len(closed) == 10                    # one per 10 ms (the first sample opens)
    (t_imu, (a,)), (t_w, (f0, f1)) = closed[-1]
    ks = np.arange(81, 91)                      # the last closed period: samples 81..90
    assert t_imu == pytest.approx(10.0 + ks.mean() * 0.001)
    assert a == pytest.approx(ks.mean()) and f1 == pytest.approx(2.0 * ks.mean())


def test_a_stamp_going_back_starts_afresh():
    avg = PeriodAverager(10.0)
    assert avg.add_imu(5.0, [1.0])
    assert not avg.add_imu(5.05, [3.0])
    assert avg.add_imu(1.0, [7.0])              # a looped replay: closes at once, alone
    assert avg.take('imu') == (1.0, [7.0])


def test_a_rate_must_be_positive():
    with pytest.raises(ValueError):
        PeriodAverager(0.0)


def _run(rate):
    bag = BAGS / 'acceleration'
    mass_p, cg_p = build_params(bag / 'params.yaml', {'filter_rate': rate})
    return replay(bag_messages(bag), mass_p, cg_p, 'reckf')


def test_at_100_hz_input_filter_rate_100_changes_nothing():
    every, averaged = _run(0.0), _run(100.0)
    for which in ('mass', 'cg'):
        a, b = getattr(every, which), getattr(averaged, which)
        for col in ('t', 'value', 'stddev'):
            np.testing.assert_array_equal(getattr(a, col), getattr(b, col), err_msg=col)


def test_filter_rate_below_the_input_rate_updates_once_per_period():
    every, half = _run(0.0), _run(50.0)
    assert len(half.mass) == pytest.approx(len(every.mass) / 2, abs=1)
    assert np.all(np.diff(half.mass.t)[1:] == pytest.approx(0.02, abs=1e-6))   # the first closes alone
    assert abs(half.mass.value[-1] - every.mass.value[-1]) < 0.01 * every.mass.value[-1]


def test_a_replay_shares_the_wheel_inputs_only_at_equal_filter_rates():
    """The replay feeds shared wheel inputs through the mass feeder's averager: with
    another rate for the CG its wheel samples would come per the mass's period, not
    as cg_node (its own averager) gets them."""
    from reckf_ros.estimators import CGEstimator, MassEstimator
    assert CGEstimator({}).share_wheels_with(MassEstimator({}))
    assert not CGEstimator({'filter_rate': 50.0}).share_wheels_with(MassEstimator({}))
