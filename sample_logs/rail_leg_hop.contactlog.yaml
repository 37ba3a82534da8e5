# contactlog simulate rail-leg --robot rail_leg --duration 10 --rate 400 --seed 0 --terrain flat --noise real (added mass, simulation only: none); `simulation` is the whole scenario
robot:
  preset: rail_leg
clock: header
topics:
  joint_states: /joint_states
  imu: null
  odometry: null
  foot_forces:
    foot: /foot_force/foot
  contact_truth: /ground_truth/contact
  joint_commands: /joint_commands
  truth_forces:
    foot: /ground_truth/foot_force/foot
  foot_contact:
    foot: /foot_contact/foot
  mocap:
    foot: /mocap/foot
joints: {}
units:
  joint_angles: rad
  foot_force_scale: 1.0
time:
  start: null
  end: null
reconstruction:
  torque: measured
estimators: {}
ground_truth: {}
simulation:
  scenario: rail-leg
  robot: rail_leg
  duration: 10.0
  rate: 400.0
  seed: 0
  terrain: flat
  roughness: 0.03
  added_mass: []
  noise: real
  dropout: 0.0
  jitter: 0.0
  controller:
    unload_time: 0.04
    start: 1.0
    start_spread: 0.1
    heading: true
  contact:
    compliant: true
    stiffness: 14746.929042815442
    contact_time: 0.009
    damping: 168.98735898644475
    damping_ratio: 1.0
    damping_depth: 2.0
    friction: 0.9
    rolling_friction: 0.0
    spinning_friction: 0.0
    spread: 0.15
  actuators:
    lag: 0.003
    coulomb: 0.4850063999999999
    viscous: 0.027373981953672716
    coulomb_speed: 0.05
    ripple: 0.06062579999999999
    spread: 0.3
    torque_speed: true
    rated_speed: null
  pushes:
    rate: 0.1
    force: 0.1
    duration: 0.15
    after: 1.5
  joints:
    position_noise: 0.0002
    velocity_noise: 0.02
    position_resolution: 1.52587890625e-05
    velocity_resolution: 0.0009765625
    rail_position_noise: 0.0001
    rail_velocity_noise: 0.022147234590350104
    rail_resolution: 7.62939453125e-06
  torque_sensor:
    location: output
    noise: 0.24250319999999995
    bias: 0.24250319999999995
    resolution: 0.03125
  imu:
    output: full
    gyro_noise: 0.0003
    gyro_bias: 0.005
    gyro_bias_walk: 5.0e-05
    accel_noise: 0.002
    accel_bias: 0.05
    accel_bias_walk: 0.0005
    orientation_noise: 0.001
    attitude_error: 0.005
    attitude_time: 2.0
    yaw_drift: 0.001
    gyro_resolution: 6.103515625e-05
    accel_resolution: 0.0009765625
    orientation_resolution: 9.5367431640625e-07
  odometry:
    position_noise: 0.0005
    orientation_noise: 0.001
    velocity_noise: 0.011073617295175052
    angular_velocity_noise: 0.005
    velocity_error: 0.04429446918070021
    velocity_time: 0.3
    velocity_scale: 0.03
    height_error: 0.005
    attitude_error: 0.005
    error_time: 2.0
    yaw_drift: 0.0005
    gyro_bias: 0.001
    jump_rate: 0.05
    jump_size: 0.015
    jump_yaw: 0.02
    position_resolution: 1.52587890625e-05
    velocity_resolution: 0.000244140625
  force_sensor:
    output: xyz
    lag: 0.01
    hysteresis: 1.6166880000000001
    noise: 1.6166880000000001
    resolution: 0.125
    gain_error: 0.3
    bias: 8.083440000000001
    drift: 0.8083440000000001
    ticks_per_newton: 2.0
  switch:
    enabled: true
    'on': 12.12516
    'off': 6.4667520000000005
    bounce_probability: 0.5
    bounce_time: 0.02
    bounce_toggles: 3
  mocap:
    enabled: true
    rate: 200.0
    noise: 0.00025
    marker_offset: 0.0025
    dropout_rate: 0.2
    dropout_time: 0.15
