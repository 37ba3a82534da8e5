# contactlog simulate rail-leg --robot rail_leg --duration 10 --rate 400 --seed 0 --terrain flat --noise paper (added mass, simulation only: none)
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
joints: {}
units:
  joint_angles: rad
  foot_force_scale: 1.0
time:
  start: null
  end: null
estimators: {}
ground_truth: {}
