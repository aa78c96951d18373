"""The tyre calibrators on LinearKF equal the scalar Kalman step they were written with."""
import numpy as np

from reckf_ros.estimators.tyre import RollingRadius


def test_rolling_radius_on_linear_kf_equals_the_hand_written_scalar_step():
    rng = np.random.default_rng(2)
    r = RollingRadius(0.31, 0.02, 1e-4, 0.05, 16.0)
    value, P, q = 0.31, (0.02 * 0.31) ** 2, (1e-4 * 0.31) ** 2
    for k in range(2000):
        r.predict(0.01)
        P += q * 0.01
        omega = 40.0 + 5.0 * np.sin(0.01 * k)
        v = omega * 0.305 * (1.0 - 0.002) + rng.normal() * 0.03
        if k % 500 == 7:
            v += 3.0                                     # an outlier: the gate refuses it
        applied = r.update(v, omega, 0.002, 0.03 ** 2)
        H = omega * (1.0 - 0.002)
        y, S = v - H * value, H * H * P + 0.03 ** 2
        assert applied == (y * y <= 16.0 * S)
        if applied:
            K = P * H / S
            value, P = value + K * y, P * (1.0 - K * H)
        assert np.isclose(r.value, value, rtol=1e-13) and np.isclose(r.P, P, rtol=1e-9)
    assert r.rejections == 4 and r.updates == 1996
    assert abs(r.value - 0.305) < 1e-3
