"""Pure-Python (numpy) straight-line simulator of a four-wheel in-wheel-motor EV.

No ROS imports. ``vehicle`` (dynamics, integrator), ``tyre`` (slip, Pacejka),
``sensors`` (noisy sampling onto the bag topics), ``scenarios`` (the named
runs); for the mixed drive ``drive`` (7-state model, load change),
``driver`` (phases), ``road`` (grade by distance), ``body`` (suspension
pitch, IMU kinematics) and ``effects`` (the switchable real-sensor effects).
A plan that steers (``turns``) runs the two-track model instead:
``chassis``, ``combined`` (combined-slip tyres), ``steering``, ``turning``,
``turn_drive``, ``imu3d``, ``sensors_turns``. :func:`run` simulates a scenario and samples its sensors.
"""
from __future__ import annotations

from reckf_ros.sim.drive import LoadChange, simulate_drive
from reckf_ros.sim.scenarios import DEFAULT_SEED, SCENARIOS, Scenario, get
from reckf_ros.sim.sensors import SensorConfig, sample
from reckf_ros.sim.sensors_turns import sample_turns
from reckf_ros.sim.steering import has_steering
from reckf_ros.sim.turn_drive import simulate_turns
from reckf_ros.sim.vehicle import (Manoeuvre, Powertrain, Truth, VehicleParams,
                                   simulate)

__all__ = ['DEFAULT_SEED', 'SCENARIOS', 'Scenario', 'get', 'SensorConfig', 'sample',
           'Manoeuvre', 'Powertrain', 'Truth', 'VehicleParams', 'simulate', 'run',
           'LoadChange', 'simulate_drive']


def run(scenario: Scenario | str, seed: int = DEFAULT_SEED, duration: float | None = None,
        substeps: int = 1):
    """(truth, samples) of one scenario: integrate, then sample the sensors."""
    if isinstance(scenario, str):
        scenario = get(scenario)
    limit = scenario.duration if duration is None else duration
    if scenario.plan is not None and has_steering(scenario.plan):
        chassis = scenario.chassis_params
        truth = simulate_turns(scenario.true_vehicle, scenario.powertrain, scenario.plan,
                               chassis, v0=scenario.v0, duration=limit, substeps=substeps)
        return truth, sample_turns(truth, scenario.sensor_config, seed, chassis)
    if scenario.plan is not None:
        truth = simulate_drive(scenario.true_vehicle, scenario.powertrain, scenario.plan,
                               scenario.road_profile, v0=scenario.v0, duration=limit,
                               load=scenario.load, substeps=substeps)
    else:
        truth = simulate(scenario.true_vehicle, scenario.powertrain, scenario.manoeuvre,
                         v0=scenario.v0, duration=limit, grade=scenario.grade,
                         stop_speed=scenario.stop_speed, substeps=substeps)
    return truth, sample(truth, scenario.sensor_config, seed)
