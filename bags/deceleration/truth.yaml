# The simulator's truth: for measurement scripts and tests only.
# The estimators never read this file (params.yaml is what they are told).
scenario: deceleration
seed: 1
command: simulate --scenario deceleration
effects: []
effect_descriptions: {}
duration_s: 6.0
vehicle:
  mass: 1270.0
  front_axle_distance: 1.015
  cg_height: 0.55
  wheelbase: 2.91
  wheel_radius: 0.31
  wheel_inertia: 1.2
  drag_coefficient: 0.3
  frontal_area: 2.2
  air_density: 1.206
  rolling_resistance: 0.012
  gravity: 9.81
  slip_stiffness_front: 28.0
  slip_stiffness_rear: 28.0
  rolling_radius: 0.31
  lever_radius: 0.31
  tyre:
    C: 1.65
    D: 1.0
    E: 0.0
    slip_offset: 0.0
  load_transfer_tau: 0.05
sensors:
  imu_rate: 100.0
  wheel_rate: 100.0
  velocity_rate: 50.0
  truth_rate: 10.0
  imu_noise: 0.15
  imu_bias: 0.0
  gyro: false
  gyro_noise: 0.002
  wheel_speed_noise: 0.005
  torque_noise: 1.0
  speed_noise: 0.02
  outlier_fraction: 0.0
  outlier_sigmas:
  - 20.0
  - 100.0
  outliers:
    imu: 0
    wheel_torque: 0
    wheel_speed: 0
road:
  grade: 0.0
