# Robustness of the cylinder robot: the paper_fig3 objects placed anywhere
# within +-5 cm, at any yaw, scaled 0.8-1.2, five seeds, the frontier
# strategy (docs/decisions.md, "Going where it never touched"), 20 m each.
# The robot knows only its workspace (+-0.6 m around the origin, which holds
# every placement), its start 0.6 m off along -y and that the object lies
# along +y; the budget is long enough for the largest box (1.44 m² at scale
# 1.2: a 10 cm swath needs about 14 m of travel to pass over it once).
# sweeps/robust_cylinder_paper.yaml runs the same cases with the paper's
# greedy and global strategies at 6 m.
#   drake-tactile sweep sweeps/robust_cylinder.yaml --out out/sweeps/robust_cylinder
name: robust_cylinder
scenario: box_greedy
set:
  - "stop.max_travel=20.0"
  - "stop.max_sim_time=600.0"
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
strategies: [frontier]
