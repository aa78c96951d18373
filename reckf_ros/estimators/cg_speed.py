r"""The CG's speed observer: the accelerometer offset drifts with distance (a road's grade).

:class:`~reckf_ros.signals.SpeedObserver` fuses the ground speed with the
accelerometer, whose offset :math:`b` holds :math:`g\sin\theta` of the
grade. Its random walk is in time, :math:`\sigma_b^2\,\Delta t`; but a grade
is a function of the distance driven, so its part of :math:`b` changes at
:math:`g\,\kappa\,v` (:math:`\kappa = d\theta/ds`): fast on a motorway, not
at all at a stop. Here the offset's process noise is

.. math:: Q_b = (\sigma_b^2 + \sigma_s^2\,|v|)\,\Delta t

(:math:`\sigma_b` ``speed_observer_bias_drift``, the sensor's own drift per
:math:`\sqrt{s}`; :math:`\sigma_s` ``speed_observer_grade_drift`` per
:math:`\sqrt{m}`, the road's). A lag of :math:`b` behind a grade change is a
speed error, and at 15 m/s 0.01 m/s of it is a slip error of 0.0007, 10 % of
a moderate slip: the CG's loads are that far off while the offset lags.
When the IMU has a gyro the CG estimator takes the gyro's pitch angle off
the accelerometer before this observer integrates it
(:meth:`~.cg.CGEstimator._gyro_pitch`), and the offset is left with the
start's angle and the sensor biases; the drift per metre is kept there too
(measured, README 'Tyres known only roughly').
"""
from __future__ import annotations

from ..signals import SpeedObserver


class GradeSpeedObserver(SpeedObserver):
    """SpeedObserver whose offset also drifts per metre driven (module docstring)."""

    def __init__(self, speed_noise: float, accel_noise: float, bias_drift: float,
                 bias_stddev: float, grade_drift: float = 0.0):
        self.grade_drift = grade_drift
        super().__init__(speed_noise, accel_noise, bias_drift, bias_stddev)

    @classmethod
    def from_params(cls, c) -> 'GradeSpeedObserver':
        """The observer from a config of the one table (the CG estimator's)."""
        return cls(c.speed_noise_stddev, c.speed_observer_accel_noise,
                   c.speed_observer_bias_drift, c.speed_observer_bias_stddev,
                   c.speed_observer_grade_drift)

    def set_params(self, c) -> None:
        super().set_params(c)
        self.grade_drift = c.speed_observer_grade_drift

    def _extra_offset_noise(self, v: float, dt: float) -> float:
        r"""The grade's part of Q_b (module docstring): :math:`\sigma_s^2\,|v|\,\Delta t`."""
        return self.grade_drift ** 2 * abs(v) * dt
