# contactlog simulate walk --robot anymal_b --duration 10 --rate 400 --seed 0 --terrain flat --noise real (added mass, simulation only: none); `simulation` is the whole scenario
robot:
  preset: anymal_b
clock: header
topics:
  joint_states: /joint_states
  imu: /imu
  odometry: /odom
  foot_forces:
    LF_FOOT: /foot_force/LF
    RF_FOOT: /foot_force/RF
    LH_FOOT: /foot_force/LH
    RH_FOOT: /foot_force/RH
  contact_truth: /ground_truth/contact
  joint_commands: /joint_commands
  truth_forces:
    LF_FOOT: /ground_truth/foot_force/LF
    RF_FOOT: /ground_truth/foot_force/RF
    LH_FOOT: /ground_truth/foot_force/LH
    RH_FOOT: /ground_truth/foot_force/RH
  foot_contact: {}
  mocap: {}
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
  scenario: walk
  robot: anymal_b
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
    stiffness: 9493.06817524959
    contact_time: 0.009
    damping: 108.78254821435185
    damping_ratio: 1.0
    damping_depth: 2.0
    friction: 0.9
    rolling_friction: 0.0
    spinning_friction: 0.0
    spread: 0.15
  actuators:
    lag: 0.003
    coulomb: 0.5698834944645466
    viscous: 0.03765754124289016
    coulomb_speed: 0.05
    ripple: 0.07123543680806832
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
    rail_position_noise: 0.00013707263111266914
    rail_velocity_noise: 0.025929544068641897
    rail_resolution: 1.52587890625e-05
  torque_sensor:
    location: output
    noise: 0.2849417472322733
    bias: 0.2849417472322733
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
    position_noise: 0.0006853631555633458
    orientation_noise: 0.001
    velocity_noise: 0.012964772034320948
    angular_velocity_noise: 0.005
    velocity_error: 0.05185908813728379
    velocity_time: 0.3
    velocity_scale: 0.03
    height_error: 0.006853631555633457
    attitude_error: 0.005
    error_time: 2.0
    yaw_drift: 0.0005
    gyro_bias: 0.001
    jump_rate: 0.05
    jump_size: 0.02056089466690037
    jump_yaw: 0.02
    position_resolution: 1.52587890625e-05
    velocity_resolution: 0.000244140625
  force_sensor:
    output: xyz
    lag: 0.01
    hysteresis: 1.4948182455111003
    noise: 1.4948182455111003
    resolution: 0.125
    gain_error: 0.3
    bias: 7.474091227555502
    drift: 0.7474091227555502
    ticks_per_newton: 2.0
  switch:
    enabled: false
    'on': 11.211136841333252
    'off': 5.979272982044401
    bounce_probability: 0.5
    bounce_time: 0.02
    bounce_toggles: 3
  mocap:
    enabled: false
    rate: 200.0
    noise: 0.0003426815777816729
    marker_offset: 0.0034268157778167287
    dropout_rate: 0.2
    dropout_time: 0.15
