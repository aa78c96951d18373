"""The vehicle models against values worked out by hand for the Table 3 vehicle.

m = 1270 kg, a = 1.015 m, b = 1.895 m, L = 2.91 m, h = 0.55 m, R = 0.31 m,
J = 1.2 kg m^2, C_D = 0.30, A = 2.2 m^2, rho = 1.206 kg/m^3, f_roll = 0.012.
"""
import math

import pytest

from reckf_ros import models

M, A, B, L, H, G = 1270.0, 1.015, 1.895, 2.91, 0.55, 9.81


def test_tyre_force_uses_angular_acceleration():
    # (300 N m - 1.2 kg m^2 * 5 rad/s^2) / 0.31 m = 294 / 0.31
    assert models.tyre_force(300.0, 5.0, 0.31, 1.2) == pytest.approx(948.3870967741935, rel=1e-12)
    # no angular acceleration: T / R
    assert models.tyre_force(310.0, 0.0, 0.31, 1.2) == pytest.approx(1000.0, rel=1e-12)


def test_tyre_force_elementwise_for_four_wheels():
    f = models.tyre_force([100.0, 100.0, -50.0, 0.0], [0.0, 10.0, 0.0, 0.0], 0.5, 1.0)
    assert list(f) == pytest.approx([200.0, 180.0, -100.0, 0.0])


def test_drag_at_20_m_s():
    # 0.5 * 1.206 * 0.30 * 2.2 * 20^2 = 159.192 N, opposing the motion
    assert models.drag_force(20.0, 0.30, 2.2, 1.206) == pytest.approx(159.192, rel=1e-12)
    assert models.drag_force(-20.0, 0.30, 2.2, 1.206) == pytest.approx(-159.192, rel=1e-12)


def test_longitudinal_dynamics_eq3():
    # (2000 - 159.192) / 1270 - 9.81 * 0.012
    a_x = models.longitudinal_acceleration(M, 2000.0, 20.0, 0.30, 2.2, 1.206, 0.012, G)
    assert a_x == pytest.approx(1.3317351181102361, rel=1e-12)


def test_axle_loads_at_rest():
    front, rear = models.axle_loads(M, A, 0.0, L, H, G)
    assert front == pytest.approx(8113.13969072165, rel=1e-12)   # m g b / L
    assert rear == pytest.approx(4345.56030927835, rel=1e-12)    # m g a / L


def test_axle_loads_move_to_the_rear_under_acceleration():
    # transfer m h a_x / L = 1270 * 0.55 * 2 / 2.91 = 480.0687 N (Eq. 5 corrected sign)
    front, rear = models.axle_loads(M, A, 2.0, L, H, G)
    assert front == pytest.approx(8113.13969072165 - 480.06872852233676, rel=1e-12)
    assert rear == pytest.approx(4345.56030927835 + 480.06872852233676, rel=1e-12)
    assert front + rear == pytest.approx(M * G, rel=1e-12)
    # braking moves it forward
    front_b, rear_b = models.axle_loads(M, A, -2.0, L, H, G)
    assert front_b > 8113.14 and rear_b < 4345.56


def test_slip_eq7_driving_braking_and_standstill():
    assert models.slip_ratio(50.0, 15.0, 0.31) == pytest.approx(0.5 / 15.5, rel=1e-12)
    assert models.slip_ratio(45.0, 15.0, 0.31) == pytest.approx((13.95 - 15.0) / 15.0, rel=1e-12)
    assert models.slip_ratio(15.0 / 0.31, 15.0, 0.31) == pytest.approx(0.0, abs=1e-15)
    assert math.isnan(models.slip_ratio(0.0, 0.0, 0.31))
    assert math.isnan(models.slip_ratio(0.5, 0.1, 0.31, min_speed=0.5))


def test_linear_tyre_and_its_inverse():
    # C_x = 28, s = 0.01, F_z = 4000 N -> 1120 N, and back
    assert models.linear_tyre_force(28.0, 0.01, 4000.0) == pytest.approx(1120.0, rel=1e-12)
    assert models.normal_load_from_slip(1120.0, 0.01, 28.0) == pytest.approx(4000.0, rel=1e-12)


def test_road_specific_force_removes_body_pitch():
    # 1.5 deg/g of squat: k = 0.0261799 rad / 9.81 m/s^2; the body IMU reads
    # a (1 + g k) = 1.4 * 1.0261799 for a = 1.4 m/s^2
    k = math.radians(1.5) / 9.81
    assert models.road_specific_force(1.4 * (1.0 + 9.81 * k), k, 9.81) == pytest.approx(1.4)
    assert models.road_specific_force(1.4, 0.0, 9.81) == 1.4
