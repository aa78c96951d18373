r"""Signal conditioning for the estimators (no ROS): differentiator, speed observer.

Both are causal (they use only samples up to now) and take plain floats with
their own timestamps, so they behave identically online and offline.
"""
from __future__ import annotations

import math
from collections import deque
from operator import mul

from .filters import LinearKF

#: SpikeFilter: the robust scale s (mean absolute prediction error) times this is sigma
#: for Gaussian noise (sqrt(pi/2) = 1.2533, rounded): a unit of ``threshold``, not a tuning
SPIKE_SIGMA_PER_SCALE = 1.25
#: SpikeFilter: each error term of the scale is clipped at this many scales (plus the
#: floor), so a spike barely moves it: a robust-statistics convention (the spike test
#: itself is ``threshold``), not a tuning
SPIKE_SCALE_CLIP = 3.0
#: SpikeFilter: samples at a signal's start (and after a restart) taken unchecked while
#: the scale settles (about 1/``alpha`` at the default 0.2); it acts on those few
#: samples only, so it is not a tuning
SPIKE_WARMUP = 5


class CausalSlope:
    r"""Derivative of a sampled signal: least-squares slope over the last N samples.

    .. math::
        \dot y(t_k) \approx \frac{\sum_j (t_j - \bar t)(y_j - \bar y)}{\sum_j (t_j - \bar t)^2},
        \quad j = k-N+1 \dots k

    A causal first-order Savitzky-Golay filter that also handles uneven
    sampling. Its delay is half the window ((N-1)/2 samples); its noise gain
    is :math:`\sigma_y \sqrt{12 / (N (N^2-1))} / \Delta t` against
    :math:`\sqrt 2\,\sigma_y/\Delta t` for the raw difference (N = 5: 3.2x less).
    ``y`` may be a vector (the four wheels at once); ``value`` is ``None``
    until two samples are in.
    """

    def __init__(self, window: int = 5, size: int = 1):
        if int(window) < 2:
            raise ValueError(f'window must be >= 2 samples, got {window}')
        self.window = int(window)
        self.size = int(size)
        self.reset()

    def reset(self) -> None:
        # the window in plain floats: stamps, and one column per channel (a few
        # samples of four wheels cost less in Python than numpy's call overhead)
        self._t = deque(maxlen=self.window)
        self._y = [deque(maxlen=self.window) for _ in range(self.size)]
        self._last_t: float | None = None
        self.value = None

    def add(self, t: float, y) -> list | None:
        """One sample (``y``: a number, or ``size`` numbers); the slope per channel
        (a list), or ``None`` before the second sample."""
        if self._last_t is not None and not t > self._last_t:
            return self.value          # duplicate or older stamp: ignore
        self._t.append(t)
        if self.size == 1 and not hasattr(y, '__len__'):
            self._y[0].append(float(y))
        else:
            for col, v in zip(self._y, y):
                col.append(float(v))
        self._last_t = t
        n = len(self._t)
        if n < 2:
            return None
        ts = [tj - t for tj in self._t]    # relative times: no cancellation at large stamps
        mean = sum(ts) / n
        dt = [tj - mean for tj in ts]
        den = sum(map(mul, dt, dt))
        # sum(dt) = 0, so sum(dt (y - mean y)) = sum(dt y)
        self.value = [sum(map(mul, dt, col)) / den for col in self._y]
        return self.value


class SpeedObserver:
    r"""Ground speed from the velocity topic fused with the accelerometer.

    A linear Kalman filter on :math:`x = [v, b]` (speed, accelerometer offset
    including :math:`g\sin\theta` of a grade), driven by the specific force
    :math:`a_x`:

    .. math::
        v_{k+1} = v_k + (a_x - b_k)\,\Delta t, \qquad b_{k+1} = b_k + w_b, \qquad
        z = v + n_v

    Process noise from the accelerometer noise :math:`\sigma_a`
    (``speed_observer_accel_noise``) and the offset drift :math:`\sigma_b`
    (``speed_observer_bias_drift``); the offset starts at 0 with
    ``speed_observer_bias_stddev``; measurement noise :math:`\sigma_v`
    (``speed_noise_stddev``). The slips of
    Eq. (7) need the speed to a centimetre per second: fused, the speed's
    error is several times smaller than the raw topic's.

    The filter is :class:`~reckf_ros.filters.LinearKF` (``filter``), given
    :math:`F = [[1, -\Delta t], [0, 1]]`, Q and the predicted state (with the
    input :math:`a_x \Delta t`) at each step; ``v`` (None until the first
    speed sample), ``b`` and ``P`` read (and write) its state.
    """

    def __init__(self, speed_noise: float, accel_noise: float, bias_drift: float,
                 bias_stddev: float):
        self.speed_noise = speed_noise
        self.accel_noise = accel_noise
        self.bias_drift = bias_drift
        self.bias_stddev = bias_stddev
        self.reset()

    @classmethod
    def from_params(cls, c) -> 'SpeedObserver':
        """The observer with its tunables from a config of the one table
        (:func:`~reckf_ros.parameters.config_class`)."""
        obs = cls(c.speed_noise_stddev, c.speed_observer_accel_noise,
                  c.speed_observer_bias_drift, c.speed_observer_bias_stddev)
        return obs

    def set_params(self, c) -> None:
        """Take new tunables from a config of the one table; the state is kept."""
        self.speed_noise = c.speed_noise_stddev
        self.accel_noise = c.speed_observer_accel_noise
        self.bias_drift = c.speed_observer_bias_drift
        self.bias_stddev = c.speed_observer_bias_stddev

    def reset(self) -> None:
        # zeros (semi-definite) until the first speed sample starts the filter
        self.filter = LinearKF([0.0, 0.0], [[0.0, 0.0], [0.0, 0.0]], None,
                               [[self.speed_noise ** 2]], semidefinite=True)
        self._started = False
        self._t: float | None = None
        self._a_x = 0.0

    @property
    def v(self) -> float | None:
        """The fused speed, m/s (None before the first speed sample)."""
        return self.filter.x_floats[0] if self._started else None

    @v.setter
    def v(self, value: float | None) -> None:
        if value is None:
            self.reset()
            return
        if not self._started:
            self._start(value)
        self.filter.x = [value, self.filter.x_floats[1]]

    @property
    def b(self) -> float:
        """The accelerometer offset, m/s^2."""
        return self.filter.x_floats[1]

    @property
    def P(self) -> list:
        """The covariance of [v, b], rows of floats (zeros before the first sample)."""
        return [list(row) for row in self.filter.P_floats]

    @P.setter
    def P(self, value) -> None:
        self.filter.P = value

    @property
    def speed_stddev(self) -> float:
        return math.sqrt(max(self.filter.P_floats[0][0], 0.0)) if self._started else math.inf

    def _start(self, v: float) -> None:
        """The first speed sample: the state [v, 0] with its prior variances."""
        self.filter.x = [v, 0.0]
        self.filter.P = [[self.speed_noise ** 2, 0.0], [0.0, self.bias_stddev ** 2]]
        self._started = True

    def propagate(self, t: float, a_x: float) -> None:
        """Advance to ``t`` with the specific force ``a_x`` held since the last step."""
        self._a_x = a_x
        if not self._started:
            self._t = t
            return
        dt = t - self._t if self._t is not None else 0.0
        self._t = t
        if not dt > 0.0:
            return
        v, b = self.filter.x_floats
        # Q = diag((sigma_a dt)^2, sigma_b^2 dt (+ a subclass's term))
        q_b = self.bias_drift ** 2 * dt + self._extra_offset_noise(v, dt)
        self.filter.predict(F=[[1.0, -dt], [0.0, 1.0]],
                            Q=[[(self.accel_noise * dt) ** 2, 0.0], [0.0, q_b]],
                            x=(v + (a_x - b) * dt, b), check=False)

    def _extra_offset_noise(self, v: float, dt: float) -> float:
        """A term added to the offset's process noise of a step of ``dt`` from the
        speed ``v`` (a subclass's, :class:`~.estimators.cg_speed.GradeSpeedObserver`);
        here none."""
        return 0.0

    def correct(self, t: float, v: float) -> None:
        r"""Fuse a ground-speed measurement stamped ``t``.

        The observer sits at the last IMU stamp; the measurement is compared
        with the speed extrapolated to its own stamp, so a few milliseconds
        between the two topics do not show up as a speed error: that
        extrapolation is the measurement's c, :math:`(a_x - \hat b)` times the
        lead, with H = [1, 0].
        """
        if not self._started:
            self._start(v)
            self._t = t
            return
        lead = t - self._t if self._t is not None else 0.0
        b = self.filter.x_floats[1]
        self.filter.update([v], H=[[1.0, 0.0]], c=[(self._a_x - b) * lead],
                           R=[[self.speed_noise ** 2]], check=False)


class StandstillDetector:
    r"""A standstill of at least a minimum duration, and the moment of driving off.

    The vehicle stands while :math:`|v| <` ``speed_threshold``; a standstill
    counts once it has lasted ``min_duration`` seconds. :meth:`update`
    returns ``True`` exactly once per counted standstill: at the first sample
    with :math:`|v| \ge` ``speed_threshold`` after it (driving off), which is
    when cargo or passengers may have changed. Times are stamps in seconds.
    """

    def __init__(self, speed_threshold: float, min_duration: float):
        self.speed_threshold = speed_threshold
        self.min_duration = min_duration
        self.reset()

    def reset(self) -> None:
        self._since: float | None = None     # stamp the current standstill began
        self._t: float | None = None
        self.standing = False                # below the threshold now

    @property
    def standstill_duration(self) -> float:
        """Seconds the current standstill has lasted (0 while moving)."""
        if self._since is None or self._t is None:
            return 0.0
        return self._t - self._since

    def update(self, t: float, speed: float) -> bool:
        """One speed sample; ``True`` when this sample ends a counted standstill."""
        self._t = t
        if abs(speed) < self.speed_threshold:
            if self._since is None:
                self._since = t
            self.standing = True
            return False
        released = self._since is not None and t - self._since >= self.min_duration
        self._since = None
        self.standing = False
        return released


class SpikeFilter:
    r"""Isolated spikes in a sampled signal (per channel), caught against its recent history.

    A local linear prediction from the accepted samples,
    :math:`\hat y_k = y_{k-1} + \bar d_{k-1}` (:math:`\bar d`: exponentially
    weighted mean of the accepted differences, weight ``alpha``), and a robust
    scale :math:`s` of the prediction error (exponentially weighted mean of
    :math:`|y_k - \hat y_k|`, each term clipped at :math:`3 s` (:data:`SPIKE_SCALE_CLIP`),
    so a spike barely moves it). A sample is a spike when

    .. math:: |y_k - \hat y_k| > \max(c \cdot 1.25\, s, \; \text{floor})

    (``threshold`` c in robust sigmas; 1.25 s is sigma for Gaussian noise,
    :data:`SPIKE_SIGMA_PER_SCALE`); none is flagged in the first
    :data:`SPIKE_WARMUP` samples.
    A spike is replaced by the prediction. At most ``max_run`` samples in a
    row are replaced (two spikes can follow each other); the next one is
    taken as it is: as a new level (slope 0) when it agrees with the last
    replaced raw sample, else as a new trend from it (slope: their
    difference), so a genuine step costs ``max_run`` samples and can never be
    locked out, and a step during a ramp steeper than the bound per sample
    (a wheel speed while accelerating) is not followed by replacing
    ``max_run`` of every ``max_run + 1`` samples of the ramp; a ramp keeps
    inside the bound (its slope is the prediction's). Works on vectors (the
    four wheels at once), channel by channel. ``changed`` flags the channels
    whose replaced run the last sample showed to be a genuine change (a user
    integrating the signal can restore what the run withheld).

    Common mode: a jump that at least ``common`` channels of one sample make
    in the same direction is a change, not a spike (a torque command reaches
    all motors together; a loose connector or a bad sample hits one
    channel), and is taken at once as a new level: a genuine step is not
    held ``max_run`` samples. ``common`` = 0 (or more than the channels)
    turns it off.
    """

    def __init__(self, threshold: float, floor: float, alpha: float = 0.2, size: int = 1,
                 max_run: int = 3, common: int = 2):
        self.threshold = threshold
        self.floor = floor
        self.alpha = alpha
        self.size = size
        self.max_run = max_run
        self.common = common
        self.spikes = 0                      # samples (channels) replaced
        self.reset()

    def reset(self) -> None:
        self._y = None                       # last output, per channel
        self._d = [0.0] * self.size          # mean difference
        self._s = [0.0] * self.size          # scale of the prediction error
        self._run = [0] * self.size          # samples replaced in a row
        self._raw = [0.0] * self.size        # last replaced raw value
        self.changed = [False] * self.size   # this sample ended a run as a genuine change
        self._count = 0

    def filter(self, y) -> tuple[list, list]:
        """(cleaned values, replaced flags) for one new sample (plain floats:
        four channels in a Python loop cost less than numpy's call overhead).

        Almost every sample lies within every channel's bound: that case (and
        the warm-up) takes the short loop below, which is the accepting branch
        of :meth:`_filter_outliers` for each channel; a sample with a channel
        beyond its bound goes through :meth:`_filter_outliers` as a whole."""
        y = list(map(float, y))
        if self._y is None:
            self._y = list(y)
            return y, [False] * self.size
        self._count += 1
        warm = self._count > SPIKE_WARMUP    # the scale needs a few samples first
        c, floor, a = self.threshold * SPIKE_SIGMA_PER_SCALE, self.floor, self.alpha
        b = 1 - a
        k_clip = SPIKE_SCALE_CLIP
        new_d, new_s = [], []
        for yi, last, d, s in zip(y, self._y, self._d, self._s):
            err = abs(yi - (last + d))
            cs = c * s
            if warm and err > (cs if cs > floor else floor):
                return self._filter_outliers(y, c, floor)
            clip = k_clip * s + floor        # accepted: the statistics follow the sample
            new_d.append(b * d + a * (yi - last))
            new_s.append(b * s + a * (err if err < clip else clip))
        self._d, self._s, self._y = new_d, new_s, y.copy()
        self._run = [0] * self.size
        self.changed = [False] * self.size
        return y, [False] * self.size

    def filter_one(self, value: float) -> tuple[float, bool]:
        """(cleaned value, replaced) for one new sample of a one-channel signal (the
        IMU's a_x): :meth:`filter`'s accepting branch on floats, every other
        case through :meth:`filter` itself."""
        last = self._y
        y = float(value)
        if last is not None:
            d, s = self._d[0], self._s[0]
            err = abs(y - (last[0] + d))
            c, floor = self.threshold * SPIKE_SIGMA_PER_SCALE, self.floor
            cs = c * s
            if not (self._count >= SPIKE_WARMUP and err > (cs if cs > floor else floor)):
                self._count += 1             # accepted, warm or not: as filter()
                a = self.alpha
                b = 1 - a
                clip = SPIKE_SCALE_CLIP * s + floor
                self._d = [b * d + a * (y - last[0])]
                self._s = [b * s + a * (err if err < clip else clip)]
                self._y = [y]
                self._run[0] = 0
                self.changed[0] = False
                return y, False
        out, flags = self.filter((y,))
        return out[0], flags[0]

    def _filter_outliers(self, y: list, c: float, floor: float) -> tuple[list, list]:
        """:meth:`filter` for a warm sample with at least one channel beyond its bound:
        common-mode change, spike (replaced) or the end of a replaced run, per channel."""
        changed = self.changed = [False] * self.size
        a, max_run = self.alpha, self.max_run
        b = 1 - a
        last_y, ds, ss, runs, raws = self._y, self._d, self._s, self._run, self._raw
        flags = [False] * self.size
        common = self._common_jump(y, c, floor) if self.common > 1 else 0
        for i, yi in enumerate(y):
            last, d, s = last_y[i], ds[i], ss[i]
            pred = last + d
            err = abs(yi - pred)
            cs = c * s
            bound = cs if cs > floor else floor
            if common and err > bound and (yi > pred) == (common > 0):
                runs[i] = 0                  # a change on several channels: a new level
                ds[i] = 0.0
            elif err > bound:                # far from the prediction
                if runs[i] < max_run:        # a spike: replaced by the prediction
                    raws[i] = yi
                    y[i] = pred
                    runs[i] += 1
                    flags[i] = True
                    self.spikes += 1
                else:
                    # after max_run replaced samples: a new level (agrees with
                    # the last replaced one) or a new trend from it
                    runs[i] = 0
                    step = yi - raws[i]
                    changed[i] = True
                    ds[i] = 0.0 if abs(step) <= bound else step
            else:
                runs[i] = 0
                ds[i] = b * d + a * (yi - last)
                clip = SPIKE_SCALE_CLIP * s + floor
                ss[i] = b * s + a * (err if err < clip else clip)
            last_y[i] = y[i]
        return y, flags

    def _common_jump(self, y, c, floor) -> int:
        """+1 / -1 when at least ``common`` channels jump beyond their bound
        upwards / downwards in this sample, else 0."""
        up = down = 0
        for yi, last, d, s in zip(y, self._y, self._d, self._s):
            pred = last + d
            bound = max(c * s, floor)
            if yi - pred > bound:
                up += 1
            elif pred - yi > bound:
                down += 1
        return 1 if up >= self.common else -1 if down >= self.common else 0
