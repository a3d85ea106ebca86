# EveR6-like dual-arm robot: motors, nominal friction and limits per joint.
# Every value here is an assumption explained in README.md beside this file, except the
# gear ratio (Table 3: 100:1 on every joint) and the ranges of joints 1, 2 and 4 (Table 1,
# already in ever6.urdf). Units: SI unless a key says otherwise.
description: EveR6 after Cho, Choi and Park (IEEE Access); Table 3 motors, 100:1 harmonic gears
defaults:
  gear_ratio: 100
joints:
  # joints 1-2: Table 3 nominal 0.151 N·m, stall 1.940 N·m, 4100 rpm
  r_joint1: &shoulder
    torque_constant: 0.0369   # N·m/A
    rotor_inertia: 1.8e-5     # kg·m² (motor + wave generator)
    current_limit: 8.18       # A, twice the nominal current 0.151/0.0369
    friction: {viscous: 0.8, coulomb: 1.0}
    limits: {acceleration: 15.0}
  r_joint2: *shoulder
  l_joint1: *shoulder
  l_joint2: *shoulder
  # joints 3-4: Table 3 nominal 0.073 N·m, stall 1.090 N·m, 6310 rpm
  r_joint3: &elbow
    torque_constant: 0.0255
    rotor_inertia: 0.9e-5
    current_limit: 5.72
    friction: {viscous: 0.4, coulomb: 0.5}
    limits: {acceleration: 15.0}
  r_joint4: *elbow
  l_joint3: *elbow
  l_joint4: *elbow
  # joints 5-6: Table 3 nominal 0.011 N·m, stall 0.074 N·m, 12700 rpm
  r_joint5: &wrist
    torque_constant: 0.0082
    rotor_inertia: 0.05e-5
    current_limit: 2.68
    friction: {viscous: 0.05, coulomb: 0.08}
    limits: {acceleration: 30.0}
  r_joint6: *wrist
  l_joint5: *wrist
  l_joint6: *wrist
