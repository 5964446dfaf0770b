# The paper's strategies on the cylinder robot, for robustness: the paper_fig3
# objects placed anywhere within +-5 cm, at any yaw, scaled 0.8-1.2, five
# seeds, the paper's greedy (28) and global (29), 6 m each. The robot knows
# only its workspace (+-0.6 m around the origin, which holds every
# placement), its start 0.6 m off along -y and that the object lies along
# +y. sweeps/robust_cylinder.yaml runs the same cases for coverage.
#   drake-tactile sweep sweeps/robust_cylinder_paper.yaml --out out/sweeps/robust_cylinder_paper
name: robust_cylinder_paper
scenario: box_greedy
set:
  - "stop.max_travel=6.0"
  - "stop.max_sim_time=400.0"
  - "start_jitter=0.02"
  - "robot.initial_tip_position=[0.05, -0.6, 0.03]"
  - "gp.workspace_lower=[-0.6, -0.6, -0.35]"
  - "gp.workspace_upper=[0.6, 0.6, 0.35]"
objects:
  - {shape: box, size: [0.5, 0.5, 0.25]}
  - {shape: sphere, radius: 0.15}
  - {shape: cylinder, radius: 0.12, height: 0.3}
  - {shape: ellipsoid, radii: [0.2, 0.15, 0.1]}
  - {shape: mesh, path: ../models/objects/bent_tube.obj, position: [0.0, -0.07, 0.0]}
placement:
  offset_lower: [-0.05, -0.05, -0.05]
  offset_upper: [0.05, 0.05, 0.05]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.8
  scale_upper: 1.2
seeds: [0, 1, 2, 3, 4]
strategies: [greedy, global]
