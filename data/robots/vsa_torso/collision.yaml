# Collision shapes of vsa_torso (sysid.collision). Lengths in m, link frames of the URDF built
# from torso.yaml: each link is a capsule along its DH segment J_i -> F_i with the radius of the
# solid cylinder torso.yaml assumes for its mass (link 2, zero length, a sphere); the torso box
# is an assumption explained in README.md beside it.
links:
  torso:
    - {name: torso, box: {size: [0.16, 0.16, 0.40], center: [0, 0.32, -0.15]}}
  r_link1:
    - {name: link1, capsule: {radius: 0.035, from: [0, 0, 0], to: [0, 0, 0.16]}}
  r_link2:
    - {name: link2, sphere: {radius: 0.04, center: [0, 0, 0]}}
  r_link3:
    - {name: link3, capsule: {radius: 0.03, from: [0, 0, 0], to: [0, 0, 0.17]}}
  r_link4:
    - {name: link4, capsule: {radius: 0.025, from: [0, 0, 0], to: [0.09, 0, 0]}}
  l_link1:
    - {name: link1, capsule: {radius: 0.035, from: [0, 0, 0], to: [0, 0, 0.16]}}
  l_link2:
    - {name: link2, sphere: {radius: 0.04, center: [0, 0, 0]}}
  l_link3:
    - {name: link3, capsule: {radius: 0.03, from: [0, 0, 0], to: [0, 0, 0.17]}}
  l_link4:
    - {name: link4, capsule: {radius: 0.025, from: [0, 0, 0], to: [0.09, 0, 0]}}
allow: []
