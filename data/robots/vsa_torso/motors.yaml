# VSA humanoid torso: one equivalent motor per joint (assumptions in README.md).
description: VSA torso of seed 001; equivalent motor per variable stiffness actuator
defaults:
  gear_ratio: 160
  torque_constant: 0.0135     # N·m/A
  rotor_inertia: 5.0e-7       # kg·m², motor side
  current_limit: 2.78         # A: 160 · 0.0135 · 2.78 = 6.0 N·m
  friction: {viscous: 0.05, coulomb: 0.10}
  limits: {acceleration: 10.0}
joints: {}
