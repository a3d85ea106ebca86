# Mapping of the real Kinova Gen3 logs beside this file (see README.md) for
# `sysid import LOG --mapping THIS` and `sysid fit ... --mapping THIS`, with
# --robot gen3_7dof.urdf --motors motors.yaml.
# Time is a sample index at about 1 kHz; joints are numbered 1..7 in the column names.
format: csv
time-col: Time
time-unit: samples
rate: 1000
position: "Position{joint}"    # rad (also matches PositionCmptd*: ignored, not model joints)
velocity: "Velocity{joint}"    # rad/s
current: "Cur{joint}"            # A; tau = N·K·I with N·K from the motors file
map: {"1": joint_1, "2": joint_2, "3": joint_3, "4": joint_4, "5": joint_5, "6": joint_6, "7": joint_7}
