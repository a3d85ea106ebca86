# Kinova Gen3 (7 DOF) drives for the real logs beside this file (see README.md).
# Only the product N·K is known: the logs' TorqueCur columns are 9.13 x Cur on joints 1-4 and
# 5.85 x Cur on joints 5-7 (the controller's current-to-torque factor). It is given here as
# gear_ratio 1 and torque_constant N·K [N·m/A]; the gear ratio and rotor inertias are unknown,
# so no armature is known (an armature term, if asked for, must be identified).
joints:
  joint_1: &large {gear_ratio: 1, torque_constant: 9.13}
  joint_2: *large
  joint_3: *large
  joint_4: *large
  joint_5: &small {gear_ratio: 1, torque_constant: 5.85}
  joint_6: *small
  joint_7: *small
