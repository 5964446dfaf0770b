# The paper's Fig. 3e/f with spread: four strategies (greedy (28) and global
# (29) sliding, random and active point probing under the paper's travel-cost
# model) on five objects held in free space, five seeds each (a random
# placement within +-2 cm and any yaw, and a start jittered by 2 cm), 8 m of
# travel, the 6-DoF cylinder robot of section VII-A.
#   drake-tactile sweep sweeps/paper_fig3.yaml --out out/sweeps/paper_fig3
name: paper_fig3
scenario: box_greedy
set: ["stop.max_travel=8.0", "stop.max_sim_time=400.0", "start_jitter=0.02"]
objects:
  # The paper's box.
  - {shape: box, size: [0.5, 0.5, 0.25]}
  - {shape: sphere, radius: 0.15}
  - {shape: cylinder, radius: 0.12, height: 0.3}
  - {shape: ellipsoid, radii: [0.2, 0.15, 0.1]}
  # Non-convex: a tube bent into a U (models/objects/make_bent_tube.py),
  # centred on the origin.
  - {shape: mesh, path: ../models/objects/bent_tube.obj, position: [0.0, -0.07, 0.0]}
placement:
  offset_lower: [-0.02, -0.02, -0.02]
  offset_upper: [0.02, 0.02, 0.02]
  yaw_lower: 0.0
  yaw_upper: 6.283185
seeds: [0, 1, 2, 3, 4]
strategies: [greedy, global, random, active]
