"""Differentiator and speed observer against closed forms."""
import numpy as np
import pytest

from reckf_ros.signals import CausalSlope, SpeedObserver


def test_slope_is_exact_on_a_line_with_uneven_sampling():
    d = CausalSlope(5, size=2)
    for t in [1.0e9, 1.0e9 + 0.01, 1.0e9 + 0.013, 1.0e9 + 0.03, 1.0e9 + 0.041, 1.0e9 + 0.05]:
        rel = t - 1.0e9
        out = d.add(t, [3.0 * rel + 2.0, -0.5 * rel])
    assert out == pytest.approx([3.0, -0.5], rel=1e-6)


def test_slope_noise_gain_matches_the_formula():
    rng = np.random.default_rng(3)
    n, dt, sigma = 5, 0.01, 0.01
    d = CausalSlope(n)
    vals = [d.add(k * dt, rng.normal() * sigma) for k in range(20000)]
    est = np.std([v[0] for v in vals[n:]])
    expected = sigma * np.sqrt(12.0 / (n * (n * n - 1))) / dt
    assert est == pytest.approx(expected, rel=0.05)


def test_slope_ignores_repeated_or_older_stamps_and_resets():
    d = CausalSlope(3)
    assert d.add(0.0, 0.0) is None
    d.add(0.1, 1.0)
    first = d.value.copy()
    d.add(0.1, 50.0)
    d.add(0.05, 50.0)
    assert d.value == pytest.approx(first)
    d.reset()
    assert d.value is None and d.add(1.0, 0.0) is None


def test_refuses_a_window_below_two():
    with pytest.raises(ValueError):
        CausalSlope(1)


def test_speed_observer_removes_accelerometer_offset_and_beats_raw_speed():
    rng = np.random.default_rng(5)
    obs = SpeedObserver(speed_noise=0.02, accel_noise=0.15, bias_drift=0.01, bias_stddev=0.05)
    v, acc, offset = 10.0, 1.0, 0.2
    err, raw = [], []
    for k in range(3000):
        t = k * 0.01
        obs.propagate(t, acc + offset + rng.normal() * 0.15)
        if k % 2 == 0:
            meas = v + rng.normal() * 0.02
            obs.correct(t + 0.003, meas + acc * 0.003)
            raw.append(meas - v)
        if k > 1000:
            err.append(obs.v - v)
        v += acc * 0.01
    assert obs.b == pytest.approx(offset, abs=0.03)
    assert np.sqrt(np.mean(np.square(err))) < 0.4 * np.std(raw)   # about 0.007 vs 0.02 m/s
    assert obs.speed_stddev < 0.02


def test_slope_equals_a_least_squares_fit_of_the_last_window_per_channel():
    """The plain-float window (deques, four channels) against numpy's polyfit of the
    last N samples, on uneven stamps at a large offset."""
    rng = np.random.default_rng(8)
    n = 5
    d = CausalSlope(n, size=4)
    ts = 1.7e9 + np.cumsum(rng.uniform(0.005, 0.015, 40))
    ys = rng.normal(size=(40, 4)) + np.outer(ts - ts[0], [1.0, -2.0, 0.5, 3.0])
    for k, (t, y) in enumerate(zip(ts, ys)):
        out = d.add(float(t), y.tolist())
        if k == 0:
            assert out is None
            continue
        lo = max(0, k - n + 1)
        ref = [np.polyfit(ts[lo:k + 1] - t, ys[lo:k + 1, c], 1)[0] for c in range(4)]
        assert out == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_spike_filter_takes_a_step_on_several_channels_at_once():
    """A torque command reaches all four motors together: a step that several
    channels make in one sample is a change, taken at once; a jump on one
    channel is still a spike. With the common-mode rule off the step is held
    ``max_run`` samples."""
    from reckf_ros.signals import SpikeFilter

    def feed(common, step_channels):
        f = SpikeFilter(8.0, 5.0, size=4, max_run=3, common=common)
        rng = np.random.default_rng(0)
        flags = []
        for k in range(40):
            y = 100.0 + rng.normal(0.0, 0.5, 4)
            if k >= 20:
                y[step_channels] += 200.0
            flags.append(f.filter(y)[1])
        return np.array(flags)

    assert not feed(2, [0, 1, 2, 3])[20:].any()          # step on four: no hold
    assert not feed(2, [0, 1])[20:].any()                # on one axle: no hold
    assert feed(0, [0, 1, 2, 3])[20:23].all()            # rule off: held 3 samples
    single = feed(2, [2])
    assert single[20:23, 2].all() and not single[20:, [0, 1, 3]].any()


def _hand_written_speed_observer(steps, sn, sa, sb, sb0):
    """The 2x2 algebra SpeedObserver had before it ran on LinearKF (a reference)."""
    v = t = None
    b, a_x, P, out = 0.0, 0.0, None, []
    for kind, tk, value in steps:
        if kind == 'imu':
            a_x = value
            if v is None:
                t = tk
                continue
            dt, t = tk - t, tk
            v += (a_x - b) * dt
            (p00, p01), (p10, p11) = P
            n00 = p00 - dt * (p10 + p01) + dt * dt * p11 + (sa * dt) ** 2
            P = [[n00, p01 - dt * p11], [p01 - dt * p11, p11 + sb ** 2 * dt]]
        elif v is None:
            v, t, P = value, tk, [[sn ** 2, 0.0], [0.0, sb0 ** 2]]
        else:
            (p00, p01), (_, p11) = P
            s = p00 + sn ** 2
            k0, k1 = p00 / s, p01 / s
            y = value - (v + (a_x - b) * (tk - t))
            v, b = v + k0 * y, b + k1 * y
            P = [[(1 - k0) * p00, (1 - k0) * p01], [(1 - k0) * p01, p11 - k1 * p01]]
        out.append((v, b, *P[0], P[1][1]))
    return out


def test_speed_observer_on_linear_kf_equals_the_hand_written_algebra():
    rng = np.random.default_rng(8)
    steps = []
    for k in range(2000):
        steps.append(('imu', k * 0.01, 0.5 + 0.2 * np.sin(k * 0.01) + rng.normal() * 0.1))
        if k % 5 == 2:
            steps.append(('speed', k * 0.01 + 0.004, 5.0 + 0.005 * k + rng.normal() * 0.02))
    obs = SpeedObserver(speed_noise=0.02, accel_noise=0.15, bias_drift=0.01, bias_stddev=0.05)
    got = []
    for kind, t, value in steps:
        (obs.propagate if kind == 'imu' else obs.correct)(t, value)
        if obs.v is not None:
            got.append((obs.v, obs.b, *obs.P[0], obs.P[1][1]))
    ref = _hand_written_speed_observer(steps, 0.02, 0.15, 0.01, 0.05)
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-15)
