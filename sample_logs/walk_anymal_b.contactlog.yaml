# contactlog simulate walk --robot anymal_b --duration 10 --rate 400 --seed 0 --terrain flat --noise paper (added mass, simulation only: none)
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
joints: {}
units:
  joint_angles: rad
  foot_force_scale: 1.0
time:
  start: null
  end: null
estimators: {}
ground_truth: {}
