"""Raw-input spike check (signals.SpikeFilter) and its use on torque and wheel speeds."""
import numpy as np
import pytest

from reckf_ros.estimators import CGEstimator, MassEstimator
from reckf_ros.signals import SpikeFilter


def _signal(seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 20.0, 0.01)
    clean = np.where(t < 5, 0.0, np.minimum((t - 5) * 530.0, 160.0)) + np.where(t > 12, -300.0, 0.0)
    clean = clean + rng.normal(size=t.size)
    hit = rng.random(t.size) < 0.01
    spiky = clean + hit * rng.choice([-1.0, 1.0], t.size) * rng.uniform(20.0, 100.0, t.size)
    return clean, spiky, hit


def _run(f, values):
    out, flags = zip(*(f.filter([v]) for v in values))
    return np.array(out)[:, 0], np.array(flags)[:, 0]


def test_spikes_replaced_ramps_and_steps_pass():
    clean, spiky, hit = _signal()
    out, flags = _run(SpikeFilter(8.0, 2.0), spiky)
    assert (flags & hit).sum() >= 0.85 * hit.sum()
    assert (flags & ~hit).sum() <= 5            # the ramp start (1) and the step (3)
    big = hit & (np.abs(spiky - clean) > 30.0)
    big[:10] = False                            # the scale warms up over 5 samples
    assert np.abs(out - clean)[big].max() < 10.0
    # a step or a ramp is followed after one sample: never locked out
    assert np.abs(out - clean)[1210:].max() < 10.0


def test_clean_signal_untouched():
    clean, _, _ = _signal(seed=2)
    out, flags = _run(SpikeFilter(8.0, 2.0), clean)
    # the ramp start (one sample) and the step (max_run = 3 samples) only
    assert flags.sum() <= 4 and np.abs(out - clean).max() < 400.0


def test_a_new_level_is_taken_after_max_run_samples():
    f = SpikeFilter(8.0, 0.1, max_run=3)
    for k in range(20):
        f.filter([0.0])
    assert [bool(f.filter([50.0])[1][0]) for _ in range(5)] == [True, True, True, False, False]
    assert f.filter([50.0])[0][0] == 50.0


def test_two_spikes_in_a_row_are_both_caught():
    f = SpikeFilter(8.0, 0.1, max_run=3)
    for k in range(20):
        f.filter([1.0 + 0.01 * (k % 2)])
    outs = [f.filter([v]) for v in (16.0, -14.0, 1.0, 1.01)]
    assert [bool(m[0]) for _, m in outs] == [True, True, False, False]
    assert all(abs(o[0] - 1.0) < 0.1 for o, _ in outs)


@pytest.mark.parametrize('cls', [MassEstimator, CGEstimator])
def test_wheel_spikes_counted_and_replaced(cls):
    est = cls()
    rng = np.random.default_rng(4)
    for k in range(200):
        t = 0.01 * k
        tq = np.full(4, 150.0) + rng.normal(size=4)
        w = np.full(4, 30.0 + 0.05 * k) + rng.normal(size=4) * 0.005
        if k in (50, 120):
            tq[1] += 80.0
            w[2] += 0.4
        est.add_wheel_torque(t, tq)
        est.add_wheel_speed(t, w)
        if k in (50, 120):
            assert abs(est.wheels.torque[1] - 150.0) < 10.0
            assert abs(est.wheels.omega[2] - (30.0 + 0.05 * k)) < 0.05
    assert est.rejected['wheel_torque_spike'] == 2
    assert est.rejected['wheel_speed_spike'] == 2
    _, _, values = est.diagnostics()
    assert values['rejected.wheel_speed_spike'] == '2'


def test_one_channel_path_is_the_filter_itself():
    # filter_one is filter()'s accepting branch on floats; spikes, runs, steps and
    # the warm-up go through filter(): the same outputs, flags and state
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(0.0, 0.05, 600)) + rng.normal(0.0, 0.02, 600)
    y[[3, 6, 40, 41, 200, 201, 202, 203]] += 5.0     # in the warm-up, at its end, two, a step
    y[400:] += 2.0
    a, b = SpikeFilter(8.0, 0.3, 0.2, size=1), SpikeFilter(8.0, 0.3, 0.2, size=1)
    for v in y:
        out, flags = a.filter((v,))
        one, replaced = b.filter_one(v)
        assert (out[0], flags[0]) == (one, replaced)
        assert (a._d, a._s, a._y, a._run, a.changed, a._count) == \
            (b._d, b._s, b._y, b._run, b.changed, b._count)
    assert a.spikes == b.spikes >= 5
