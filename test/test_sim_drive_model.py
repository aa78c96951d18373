"""The drive's 7-state model and its integration: Jacobian, step size, driver."""
from __future__ import annotations

import numpy as np
import pytest

from reckf_ros.sim import scenarios
from reckf_ros.sim.drive import DriveModel, LoadChange, simulate_drive
from reckf_ros.sim.driver import DrivePlan, Driver, Phase
from reckf_ros.sim.vehicle import Powertrain, VehicleParams

pytestmark = pytest.mark.sim

DRIVE = scenarios.get('drive')
PT = Powertrain()


def _model(phases, vehicle=None):
    veh = vehicle or DRIVE.true_vehicle
    driver = Driver(DrivePlan(phases=phases), PT)
    model = DriveModel(veh, PT, driver, DRIVE.road)
    return model, driver


@pytest.mark.parametrize('phases, t, y', [
    # braking in its ramp, on the -2 % .. +6 % sag (kappa > 0)
    ((Phase('brake', 5.0, 1500.0),), 0.2, [20.0, 64.0, 64.1, 64.6, 64.5, -400.0, 700.0]),
    # cruise feedback on the 4 % climb's crest, loaded vehicle
    ((Phase('cruise', 5.0),), 1.0, [15.0, 49.5, 49.4, 49.6, 49.7, 90.0, 400.0]),
    # throttle at 1 m/s (slip guard region not reached), level
    ((Phase('throttle', 5.0, 0.4),), 2.0, [1.0, 3.4, 3.4, 3.45, 3.45, 300.0, 1100.0]),
])
def test_jacobian_matches_finite_differences(phases, t, y):
    """Analytic Jacobian of the 7-state model, the road's and the driver's terms
    included (the power limit aside, which these states do not reach)."""
    model, driver = _model(phases)
    y = np.asarray(y, dtype=float)
    driver.advance(0.0, y)
    if phases[0].kind == 'cruise':
        driver.v_ref = 16.0
        model.set_load(*LoadChange().combined(model.p, 1.0))
    _, _, jac = model.evaluate(t, y, jacobian=True)
    num = np.empty((7, 7))
    for j in range(7):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        num[:, j] = (model.evaluate(t, yp)[0] - model.evaluate(t, ym)[0]) / (2 * h)
    scale = np.abs(num).max()
    assert np.allclose(jac, num, rtol=1e-4, atol=1e-6 * scale)
    assert np.abs(num[:, 6]).max() > 0 or t == 2.0            # the road terms are tested


def test_halving_the_step_changes_no_recorded_signal_beyond_noise():
    """First 12 s of the drive (cruise, coast, throttle onto the grade), all effects."""
    kw = dict(v0=DRIVE.v0, duration=12.0, load=DRIVE.load)
    args = (DRIVE.true_vehicle, DRIVE.powertrain, DRIVE.plan, DRIVE.road_profile)
    coarse = simulate_drive(*args, substeps=1, **kw)
    fine = simulate_drive(*args, substeps=2, **kw)
    cfg = DRIVE.sensor_config
    for key, sigma in (('specific_force', cfg.imu_noise), ('omega', cfg.wheel_speed_noise),
                       ('torque', cfg.torque_noise), ('v', cfg.speed_noise)):
        diff = np.abs(getattr(coarse, key) - getattr(fine, key)).max()
        assert diff < 0.05 * sigma, (key, diff, sigma)


def test_driver_phases_end_at_their_speed_and_stop_then_hold():
    veh = VehicleParams()
    plan = DrivePlan(phases=(Phase('throttle', 20.0, 0.5, until=10.0),
                             Phase('cruise', 8.0),
                             Phase('brake', 10.0, 1500.0, until=5.0),
                             Phase('stop', 10.0, 1500.0, hold=2.0),
                             Phase('throttle', 1.0, 0.3)))
    from reckf_ros.sim.road import GradeProfile
    truth = simulate_drive(veh, PT, plan, GradeProfile(), v0=3.0, duration=60.0)
    ev = truth.events['phases']
    kinds = [p[1] for p in ev]
    assert kinds == ['throttle', 'cruise', 'brake', 'stop', 'throttle']
    k = [int(round(p[3] / truth.record_dt)) for p in ev]
    assert truth.v[k[1]] >= 10.0 > truth.v[k[1] - 1]               # throttle until 10 m/s
    # cruise holds the speed it starts at: the throttle's 0.5 s ramp-out overshoots
    # by ~ a ramp / 2 = 0.45 m/s, the P term (1/k_p = 2 s) takes it back
    cruise = truth.v[k[1]:k[2]] - truth.v[k[1]]
    a = truth.v_dot[k[1] - 1]
    assert np.abs(cruise).max() < 0.6 * a * 0.5 + 0.05 and abs(cruise[-1]) < 0.05
    assert truth.v[k[3]] <= 5.0 < truth.v[k[3] - 1]                # brake until 5 m/s
    (t_in, t_out), = truth.events['standstills']
    assert t_out - t_in == pytest.approx(2.0)
    assert truth.v[int(round(t_in / truth.record_dt))] < 0.02
    assert truth.t[-1] == pytest.approx(t_out + 1.0, abs=2e-3)
