# Normal finding (30), the PR2 (issue 12): pr2_pot_normal_finding's two
# goals, n_d1 = (-1, -1, 0) and n_d2 = (0, -1, 0), on pot-like upright
# cylinders standing on the table, whose side wall has both normals inside
# the height band the ball can touch: the shipped pot (22 cm x 14 cm) and a
# wider, lower one (26 cm x 10 cm), placed within +-5 cm on the table,
# scaled 0.92-1.06, five seeds, greedy. Nothing in the scenario is taken
# from the object (pr2_pot_normal_finding's header). A case passes the
# normal-finding criterion (summary.md) when every goal is found, the true
# normal at each goal point is within 10 deg of n_d and the travel to it
# is within 2x the shortest path on the true surface.
#   drake-tactile sweep sweeps/normal_finding_pr2.yaml --out out/sweeps/normal_finding_pr2
name: normal_finding_pr2
scenario: pr2_pot_normal_finding
include_base: true
objects:
  - {shape: cylinder, radius: 0.11, height: 0.14, on_support: true, position: [0.55, -0.19, 0.59]}
  - {shape: cylinder, radius: 0.13, height: 0.10, on_support: true, position: [0.55, -0.19, 0.57]}
placement:
  offset_lower: [-0.05, -0.05, 0.0]
  offset_upper: [0.05, 0.05, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.92
  scale_upper: 1.06
seeds: [0, 1, 2, 3, 4]
strategies: [greedy]
