# Humanoid torso with variable stiffness actuators (seed 001). The DH rows are the report's
# Tables 2.1 (right arm) and 2.2 (left arm), standard DH (eq. 2.2), angles in degrees here.
# The base poses are eq. 2.13 for the right arm and its mirror-consistent counterpart for the
# left arm; link masses and the VSA motors are assumptions explained in README.md.
description: VSA humanoid torso after seed 001 (two 4-DOF arms, standard DH)
arms:
  right:
    prefix: r_
    # eq. 2.13: [x_g; y_g; z_g] = P [x_0; y_0; z_0], so the rotation of F_0 in the global frame is P.
    base_rotation: [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    base_position: [0.0, 0.0, 0.0]      # "origin is the same as frame0 of right arm"
    dh:   # a [m], alpha [deg], d [m], theta_initial [deg]
      - [0.0,   90, 0.16, 90]
      - [0.0,  -90, 0.0,  90]
      - [0.0,   90, 0.17, 90]
      - [0.09,   0, 0.0,  90]
    limits_deg:   # lower, upper of q = theta - theta_initial
      - [-200, 20]
      - [-100, 100]
      - [-100, 100]
      - [-130, 130]
  left:
    prefix: l_
    # Chosen so that the left arm is the mirror image of the right one through the torso's
    # sagittal plane: mirror(FK_right(q)) = FK_left(-q1, -q2, -q3, q4) for every q.
    base_rotation: [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    base_position: [0.0, 0.64, 0.0]     # sagittal plane at y_g = 0.32 m (shoulders 0.32 m apart)
    dh:
      - [0.0,  -90, 0.16, 0]
      - [0.0,  -90, 0.0,  90]
      - [0.0,   90, 0.17, 90]
      - [0.09,   0, 0.0,  90]
    limits_deg:   # mirrored: joints 1-3 turn the opposite way, joint 4 the same way
      - [-20, 200]
      - [-100, 100]
      - [-100, 100]
      - [-130, 130]
links:    # the same for both arms: mass [kg], centre of mass as a fraction of J_i -> F_i, radius [m]
  - {mass: 0.60, com_fraction: 0.80, radius: 0.035}   # shoulder bracket carrying the joint-2 VSA
  - {mass: 0.50, com_fraction: 0.00, radius: 0.040}   # joint-3 VSA at the shoulder (zero-length link)
  - {mass: 0.60, com_fraction: 0.75, radius: 0.030}   # upper arm carrying the elbow VSA
  - {mass: 0.25, com_fraction: 0.60, radius: 0.025}   # forearm and hand
velocity: 3.0      # rad/s, every joint
effort: 6.0        # N·m, every joint (URDF effort; the motors file's current limit agrees)
torso:
  mass: 4.0
