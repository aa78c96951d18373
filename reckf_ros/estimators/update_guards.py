r"""The guards of an estimator's measurement update: the innovation gate, the
physical range, and the variance raise both fall back on.

:class:`UpdateGuards` is a part of :class:`~reckf_ros.estimators.base._Estimator`
(it reads the estimator's ``filter``, ``cfg``, ``updates``, ``_rejected``,
``_hard_reset`` and ``_initial_state``):

- :meth:`~UpdateGuards._gated_update`: the filter's innovation gate at
  ``innovation_gate`` times the noise scale seen (:meth:`~UpdateGuards._noise_scale`),
  reopened after ``gate_max_refusals`` refusals in a row (``gate_reopened``);
- :meth:`~UpdateGuards._keep_physical`: an updated state outside its physical
  range projected back onto it (``constrained``);
- :meth:`~UpdateGuards._raise_variance`: the state's variance raised back to
  its prior (a standstill release, a reopened gate, a projection);
- :meth:`~UpdateGuards._standstill_variances`: the variance a load change may
  have added while the vehicle stands, up to what the release raises to.
"""
from __future__ import annotations

import collections
import math
from typing import Optional, Sequence

import numpy as np

from ..filters import LinearKF

#: the median of chi-square with one degree of freedom: the NIS's median when the
#: told R is the true one (the gate's unit, not a tuning)
CHI2_1_MEDIAN = 0.455
#: the medians of chi-square with 1 and 2 degrees of freedom (the NIS of one- and
#: two-row updates)
CHI2_MEDIAN = {1: CHI2_1_MEDIAN, 2: 1.386}
#: the fewest innovations whose spread the recent noise scale reads (Eq. S9; of
#: fewer the median is too noisy)
RECENT_MIN = 9
#: the median absolute deviation of a unit normal (the MAD's consistency factor)
MAD_NORMAL = 0.6745
#: a window whose median lies this many of its standard errors off zero is
#: one-sided: a change of the state, not a noise (Eq. S9)
BIAS_SIGMAS = 3.0
#: the standard error of a normal sample's median, per sigma / sqrt(N): sqrt(pi/2)
MEDIAN_SE = math.sqrt(math.pi / 2.0)


def _median(ordered) -> float:
    """The median of an ascending sequence."""
    n = len(ordered)
    k = n // 2
    return ordered[k] if n % 2 else 0.5 * (ordered[k - 1] + ordered[k])


def _whitened(y, S) -> Optional[list]:
    """L^-1 y with S = L L^T (one or two rows), or None when S is not positive."""
    if len(y) == 1:
        s = S[0][0]
        return [y[0] / math.sqrt(s)] if s > 0.0 else None
    l11 = S[0][0]
    if not l11 > 0.0:
        return None
    l11 = math.sqrt(l11)
    l21 = S[1][0] / l11
    l22 = S[1][1] - l21 * l21
    if not l22 > 0.0:
        return None
    w1 = y[0] / l11
    return [w1, (y[1] - l21 * w1) / math.sqrt(l22)]


class UpdateGuards:
    """The innovation gate, the physical range and the variance raise of an estimator."""

    #: state indices whose variance a standstill release raises (default: all)
    _released_states: Optional[Sequence[int]] = None

    def _init_guards(self) -> None:
        self._refusals = 0                   # innovation-gate refusals in a row
        self.gate_reopened = 0               # updates applied past the gate after refusals
        self.constrained = 0                 # updates projected back into the physical range
        self._nis_median = None              # running median of the NIS (None: no update yet)
        self._batch = None                   # [count, sum of whitened innovations]
        self._batch_median = None            # running median of the batch means' NIS
        self._recent = collections.deque()   # the last whitened innovations (Eq. S9)

    def _raise_variance(self, target=None) -> None:
        """P <- P + diag(max(0, target - P_ii)) for the released states
        (``target``: the released variances by default)."""
        if target is None:
            target = self._released_variances()
        P = self.filter.P.copy()
        idx = range(len(P)) if self._released_states is None else self._released_states
        for i in idx:
            P[i, i] += max(0.0, target[i] - P[i, i])
        self.filter.P = P

    def _standstill_change(self) -> Sequence[float]:
        """Per state, the random walk (state units per sqrt(s)) of a load that may
        change while the vehicle stands (none by default)."""
        return ()

    def _standstill_variances(self) -> list[float]:
        r"""What a load change may have added to each state's variance since the
        vehicle stopped (Eq. S1; empty while it moves):

        .. math::
            \Delta_i = \min\big(q_i^2\, t_s,\ \max(0,\ P_{rel,ii} - P_{ii})\big)

        a random walk of intensity :math:`q_i` (:meth:`_standstill_change`) over
        the standstill's :math:`t_s` seconds, capped at the variance the release
        at driving off raises to (:meth:`_released_variances`). The filter's own
        P is left alone (no update uses it while standing): the published
        variance is :math:`P_{ii} + \Delta_i`; driving off after a counted
        standstill raises P to the cap (so the band goes on from where it
        stood), after a stop shorter than ``standstill_min_duration`` (too short,
        by that rule, for a load change) the growth is dropped."""
        stand = self.standstill
        q = self._standstill_change() if stand.standing else ()
        if not any(q):
            return []
        t_s = stand.standstill_duration
        target = self._released_variances()
        P = self.filter.P_floats
        return [min(qi * qi * t_s, max(0.0, float(target[i]) - P[i][i]))
                for i, qi in enumerate(q)]

    def _prior_variances(self) -> Sequence[float]:
        """The priors' variances of the filter's states (default: the initial ones)."""
        return np.diagonal(self._initial_state()[1])

    def _released_variances(self) -> Sequence[float]:
        """The variances a release raises to (default: the priors')."""
        return self._prior_variances()

    def _safe_update(self, z, u) -> bool:
        try:
            self.filter.update(z, u)
        except (ValueError, np.linalg.LinAlgError, OverflowError):
            self._hard_reset('filter_failure')
            return False
        self._track_nis(self.filter.nis)
        self._track_batches()
        self._keep_physical()
        self.updates += 1
        return True

    def _physical_range(self) -> Sequence[tuple[float, float]]:
        """(low, high) of each state the update may not leave (none by default)."""
        return ()

    def _keep_physical(self) -> None:
        r"""An updated state outside its physical range is projected back onto it,
        :math:`x_i \leftarrow \min(\max(x_i, l_i), u_i)` (estimate projection,
        Simon 2010, IET Control Theory Appl. 4(8)), and counted (``constrained``):
        an estimate that no vehicle can have is never published, whatever noise
        the update saw. An update that left the range was not to be trusted, nor
        the variance it shrank: it is raised as after a standstill, so the next
        data pull the estimate back."""
        x = self.filter.x_floats
        clipped = [min(max(v, low), high) for v, (low, high) in zip(x, self._physical_range())]
        if any(v != w for v, w in zip(clipped, x)):
            self.filter.x = np.array(clipped + list(x[len(clipped):]))
            self._raise_variance(self._prior_variances())
            self.constrained += 1

    def _track_nis(self, nis: float) -> None:
        """The running NIS median (a quantile tracker, step ``gate_scale_rate``),
        starting from chi-square's."""
        if self._nis_median is None:
            self._nis_median = CHI2_MEDIAN[len(self.filter.y_floats)]
        if not math.isfinite(nis):
            return
        eta = self.cfg.gate_scale_rate
        self._nis_median *= math.exp(eta if nis > self._nis_median else -eta)

    def _track_recent(self) -> None:
        """The last ``noise_scale_window`` whitened innovations of the update just
        tried (Eq. S9; one row: y / sqrt(S))."""
        w = _whitened(self.filter.y_floats, self.filter.S_floats)
        if w is None or len(w) != 1 or not math.isfinite(w[0]):
            return
        recent = self._recent
        recent.append(w[0])
        while len(recent) > self.cfg.noise_scale_window:
            recent.popleft()

    def _noise_scale(self) -> float:
        r"""The noise scale seen, :math:`\hat s`: how many times the told noise's
        variance the innovations have, for the mass's gate and Huber's weight,

        .. math::
            \hat s = \max\big(\hat q / 0.455,\ s_w\big), \qquad
            s_w = \big(\mathrm{med}_i\,|w_i - \mathrm{med}(w)| / 0.6745\big)^2
            \ \text{if above } j, \text{ else } 0   (S9)

        :math:`\hat q` the slow running median of the NIS (:meth:`_track_nis`,
        about 1/``gate_scale_rate`` updates to follow a change); :math:`s_w` the
        squared median absolute deviation (MAD, the robust scale; 0.6745 that of
        a unit normal) of the last N = ``noise_scale_window`` whitened innovations
        :math:`w = y/\sqrt S` (at least :data:`RECENT_MIN`), taken once it exceeds
        the jump j = ``noise_scale_jump``. A noise far heavier than told is then
        seen within a few updates: the gate and Huber's weight no longer read the
        first second of a noisy accelerometer as outliers (which slowed the mass
        from its start), and the few real outliers cannot move a median. The
        deviation is taken about the window's median, and a window whose median
        lies more than :data:`BIAS_SIGMAS` standard errors off zero is not read
        at all, so that a genuine change (every innovation large on one side,
        or half of the window before it and half after) is not taken for a
        noise: it still fails the gate and reopens it (``gate_max_refusals``).
        Below j the slow tracker alone (under the told noise s_w of 50 exceeded
        4 in none of 200 000 simulated windows, of 9 in 0.7 %)."""
        slow = self._nis_median / CHI2_1_MEDIAN
        recent = self._recent
        if len(recent) < RECENT_MIN:
            return slow
        w = sorted(recent)
        mid = _median(w)
        spread = _median(sorted(abs(v - mid) for v in w)) / MAD_NORMAL
        s_w = spread * spread
        if abs(mid) > BIAS_SIGMAS * MEDIAN_SE * spread / math.sqrt(len(w)):
            return slow                      # one-sided: a change, not a noise
        return max(slow, s_w) if s_w > self.cfg.noise_scale_jump else slow

    def _track_batches(self) -> None:
        r"""The NIS of the innovations' batch means (Eq. S4):

        .. math::
            w_k = L_k^{-1} y_k \ (S_k = L_k L_k^T), \qquad
            q = \frac{1}{N}\Big|\sum_{k=1}^{N} w_k\Big|^2

        over ``variance_factor_batch`` updates in a row. The innovations of a
        filter whose model and noise are right are white (Mehra 1970), and
        then q is chi-square with m degrees of freedom, as one update's NIS is.
        A model error that persists (a tyre curve, a suspension, a bias the
        state does not hold) correlates them: one update's NIS barely moves,
        but q grows with the correlation time, by the factor the filter's
        variance is too small by (it counts N correlated updates as N
        independent ones; the batch-means estimate of a correlated series'
        variance). Its running median is tracked like the NIS's, one step of
        ``variance_factor_batch_rate`` per batch. Applied updates only: a
        refused outlier is not the model's error."""
        size = self.cfg.variance_factor_batch
        if size < 2:
            return
        w = _whitened(self.filter.y_floats, self.filter.S_floats)
        if w is None:
            return
        if self._batch is None:
            self._batch = [0, [0.0] * len(w)]
        self._batch[0] += 1
        total = self._batch[1]
        for i, wi in enumerate(w):
            total[i] += wi
        if self._batch[0] < size:
            return
        q = sum(t * t for t in total) / self._batch[0]
        self._batch = None
        if self._batch_median is None:
            self._batch_median = CHI2_MEDIAN[len(w)]
        eta = self.cfg.variance_factor_batch_rate
        self._batch_median *= math.exp(eta if q > self._batch_median else -eta)

    def _variance_factor(self) -> float:
        r"""RECKF: the factor on the filter's variance in the published one,

        .. math::
            f = \min\big(c,\ \max(1,\ \hat s)\big), \qquad
            \hat s = \widehat{\mathrm{med}}(\mathrm{NIS}) / \mathrm{med}(\chi^2_m)   (S3)

        the a-posteriori variance factor of least squares: :math:`\hat s` is
        the larger of the running NIS-median scale (the mass's gate's;
        chi-square's median 0.455 for one row, 1.386 for the CG's two) and the
        batch means' (:meth:`_track_batches`, Eq. S4), how much larger the
        innovations are than the filter's R and P say (a noise heavier than
        told), or how much longer they stay on one side (a model error), and
        :math:`c` is ``variance_factor_cap``. The estimate is
        untouched; smaller innovations than told (:math:`\hat s < 1`) never
        narrow the band. The CKF (the baseline) publishes its own variance."""
        cap = self.cfg.variance_factor_cap
        if cap <= 1.0 or self.cfg.algorithm != 'reckf' or self._nis_median is None:
            return 1.0
        unit = CHI2_MEDIAN[len(self.filter.y_floats)]
        scale = max(self._nis_median, self._batch_median or 0.0) / unit
        return min(cap, max(1.0, scale))

    def _gated_update(self, z, u) -> Optional[str]:
        r"""One measurement update behind the filter's innovation gate.

        The core refuses an update whose normalised innovation squared
        :math:`\mathrm{NIS} = y^T S^{-1} y` exceeds ``f.gate``; here the gate
        is ``innovation_gate`` times the noise scale seen :math:`\hat s`
        (:meth:`_noise_scale`, Eq. S9), so a noise level other than the told R
        (the filters are not told the true one) neither opens nor shuts it.
        :math:`\hat s` tracks the NIS median (a quantile tracker,
        :math:`\hat q \leftarrow \hat q\, e^{\pm\eta}`; :math:`\hat s = \hat
        q / 0.455`, the median of :math:`\chi^2_1`), which the few outliers
        barely move, and takes a recent window's spread at once when that is
        far above it. After ``gate_max_refusals`` refusals in a row the state's
        variance is raised as after a standstill and the next update is applied
        without the gate (``gate_reopened``): a genuine change cannot be locked
        out. Returns ``None`` when applied, else the skip reason.
        """
        c = self.cfg
        gate = c.innovation_gate
        if self._nis_median is None:
            self._nis_median = CHI2_1_MEDIAN
        open_ = (not math.isfinite(gate)) or self._refusals >= c.gate_max_refusals
        if open_ and math.isfinite(gate):
            self._raise_variance()           # a genuine change: let the estimate move
        scale = self._noise_scale()
        self.filter.gate = None if open_ else gate * scale
        if self.filter.__class__ is LinearKF:
            self.filter.huber_k = c.robust_huber_k
            self.filter.noise_scale = scale
        try:
            applied = self.filter.update(z, u)
        except (ValueError, np.linalg.LinAlgError, OverflowError):
            self._hard_reset('filter_failure')
            return 'filter_failure'
        self._track_nis(self.filter.nis)
        self._track_recent()
        if not applied:
            self._refusals += 1
            self._rejected['innovation_gate'] += 1
            return 'innovation_gate'
        if open_ and math.isfinite(gate):
            self.gate_reopened += 1
        self._refusals = 0
        self._track_batches()
        self._keep_physical()
        self.updates += 1
        return None
