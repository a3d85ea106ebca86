# Collision shapes of ever6 (sysid.collision). Lengths in m, link frames of ever6.urdf.
# Every arm link is a capsule along its segment, radius = the radius of the solid cylinder its
# inertia in ever6.urdf assumes (izz = m r^2 / 2); the chest and head are assumptions of this
# file, explained in README.md beside it. The left arm mirrors the right one (y -> -y).
links:
  torso:
    - {name: chest, box: {size: [0.20, 0.26, 0.50], center: [0, 0, 0.20]}}
    - {name: head, sphere: {radius: 0.09, center: [0, 0, 0.58]}}
  r_link1:   # shoulder housing (joint 1 to joint 2), r from its inertia
    - {name: link1, capsule: {radius: 0.032, from: [0, 0, 0], to: [0, -0.04, 0]}}
  r_link2:   # upper-arm head (joint 2 to joint 3)
    - {name: link2, capsule: {radius: 0.04, from: [0, 0, 0], to: [0, 0, -0.1]}}
  r_link3:   # upper arm (joint 3 to the elbow)
    - {name: link3, capsule: {radius: 0.04, from: [0, 0, 0], to: [0, 0, -0.2]}}
  r_link4:   # elbow housing (joint 4 to joint 5)
    - {name: link4, capsule: {radius: 0.035, from: [0, 0, 0], to: [0, 0, -0.05]}}
  r_link5:   # forearm (joint 5 to the wrist)
    - {name: link5, capsule: {radius: 0.032, from: [0, 0, 0], to: [0, 0, -0.2]}}
  r_link6:   # hand: its cap ends at the hand tip, 0.15 m below the wrist
    - {name: link6, capsule: {radius: 0.03, from: [0, 0, 0], to: [0, 0, -0.12]}}
  l_link1:   # shoulder housing (joint 1 to joint 2), r from its inertia
    - {name: link1, capsule: {radius: 0.032, from: [0, 0, 0], to: [0, 0.04, 0]}}
  l_link2:   # upper-arm head (joint 2 to joint 3)
    - {name: link2, capsule: {radius: 0.04, from: [0, 0, 0], to: [0, 0, -0.1]}}
  l_link3:   # upper arm (joint 3 to the elbow)
    - {name: link3, capsule: {radius: 0.04, from: [0, 0, 0], to: [0, 0, -0.2]}}
  l_link4:   # elbow housing (joint 4 to joint 5)
    - {name: link4, capsule: {radius: 0.035, from: [0, 0, 0], to: [0, 0, -0.05]}}
  l_link5:   # forearm (joint 5 to the wrist)
    - {name: link5, capsule: {radius: 0.032, from: [0, 0, 0], to: [0, 0, -0.2]}}
  l_link6:   # hand: its cap ends at the hand tip, 0.15 m below the wrist
    - {name: link6, capsule: {radius: 0.03, from: [0, 0, 0], to: [0, 0, -0.12]}}
# Pairs never checked besides the automatic rule (parent-child links; links two joints apart
# that touch at the reference pose): none for ever6.
allow: []
