# Robustness of a Franka Panda from its own description (issue 33): the
# panda_box_greedy settings on four object kinds standing in front of it on
# the floor (a box, a pot, a bowl upside down, and the non-convex bent tube
# at half size, floating), placed within +-5 cm at any yaw, scaled 0.8-1.2,
# five seeds, the frontier strategy (docs/decisions.md, "Going where it
# never touched"), 8 m each: on objects this small the surface is learned
# within the first metre, and U's 5x fall from 1 m, the criterion the
# larger objects' sweeps set, needs the longer run (docs/decisions.md,
# "Parts no contact came near"). Needs `pip install -e '.[robots]'`.
#   drake-tactile sweep sweeps/robust_panda.yaml --out out/sweeps/robust_panda --workers 2
name: robust_panda
scenario: panda_box_greedy
set:
  - "stop.max_travel=8.0"
  - "stop.max_sim_time=600.0"
objects:
  - {shape: box, size: [0.16, 0.16, 0.10], on_support: true, position: [0.5, 0.0, 0.05]}
  - {shape: cylinder, radius: 0.07, height: 0.12, on_support: true, position: [0.5, 0.0, 0.06]}
  - {shape: salad_bowl, diameter: 0.22, height: 0.08, upside_down: true, position: [0.5, 0.0, 0.0]}
  # The tube of paper_fig3 at half size (19 x 12 x 5 cm), 4 cm above the floor.
  - {shape: mesh, path: ../models/objects/bent_tube.obj, scale: 0.5, position: [0.5, -0.035, 0.065]}
placement:
  offset_lower: [-0.05, -0.05, 0.0]
  offset_upper: [0.05, 0.05, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.8
  scale_upper: 1.2
seeds: [0, 1, 2, 3, 4]
strategies: [frontier]
