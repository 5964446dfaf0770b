# Normal finding (30), the cylinder robot: sphere_normal_finding's two goals,
# n_d1 = (1, -1, 0) and n_d2 = (0, -1, 1), on objects whose true surface has
# both normals (a sphere and an ellipsoid), placed within +-5 cm at any yaw,
# scaled 0.8-1.2, five seeds, greedy (the paper's strategy for it). The
# robot knows its workspace (+-0.45 m), a start 0.45 m off along -y and
# that the object lies along +y. A case passes the normal-finding criterion
# (summary.md) when every goal is found, the true normal at each goal point
# is within 10 deg of n_d and the travel to it is within 2x the shortest
# path on the true surface (issue 12).
#   drake-tactile sweep sweeps/normal_finding_cylinder.yaml --out out/sweeps/normal_finding_cylinder
name: normal_finding_cylinder
scenario: sphere_normal_finding
set:
  - "stop.max_travel=3.0"
  - "stop.max_sim_time=120.0"
  - "start_jitter=0.02"
  - "robot.initial_tip_position=[0.03, -0.45, 0.02]"
  - "gp.workspace_lower=[-0.45, -0.45, -0.45]"
  - "gp.workspace_upper=[0.45, 0.45, 0.45]"
objects:
  - {shape: sphere, radius: 0.15}
  - {shape: ellipsoid, radii: [0.2, 0.15, 0.1]}
placement:
  offset_lower: [-0.05, -0.05, -0.05]
  offset_upper: [0.05, 0.05, 0.05]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.8
  scale_upper: 1.2
seeds: [0, 1, 2, 3, 4]
strategies: [greedy]
