# The PR2 on objects it has not seen, with nothing taken from the object
# (issue 12): sweeps/robust_pr2.yaml's 26 cases (the same objects,
# placements and sizes) with the object-agnostic PR2 set on top of
# pr2_bowl_greedy:
# - robot: a start at the near edge of the arm's reach (x 0.30, the ball's
#   lowest point at z_limit), min_tip_height from the table alone, and
#   max_tip_height at the arm's reach instead of the bowl's rim;
# - gp: the extraction box is the arm's reachable region above the range
#   restriction, not a box fitted around the bowl;
# - controller: the four options of docs/controller.md section 7 (the
#   1 kHz height wall, the lost-contact normal, sliding along the height
#   limits, the push levelled at the height limits).
# Results (before and after): docs/results.md.
#   drake-tactile sweep sweeps/robust_pr2_unseen.yaml --out out/sweeps/robust_pr2_unseen
name: robust_pr2_unseen
scenario: pr2_bowl_greedy
include_base: true
set:
  - robot.initial_tip_position=[0.30, -0.19, 0.59]
  - robot.max_tip_height=0.80
  - gp.workspace_lower=[0.25, -0.55, 0.54]
  - gp.workspace_upper=[0.85, 0.15, 0.80]
  - controller.height_wall_stiffness=2000.0
  - controller.height_wall_damping=50.0
  - controller.lost_contact_normal=true
  - controller.slide_along_height_limits=true
  - controller.level_push_at_height_limits=true
objects:
  # Positions: the centre of the foot on the table top (z 0.52 m).
  - {shape: salad_bowl, diameter: 0.32, height: 0.075, position: [0.55, -0.19, 0.52]}
  - {shape: salad_bowl, diameter: 0.30, height: 0.09, position: [0.55, -0.19, 0.52]}
  - {shape: salad_bowl, diameter: 0.26, height: 0.105, position: [0.55, -0.19, 0.52]}
  # Box and pot: their centres, standing on the table top.
  - {shape: box, size: [0.20, 0.15, 0.10], on_support: true, position: [0.55, -0.19, 0.57]}
  - {shape: cylinder, radius: 0.11, height: 0.14, on_support: true, position: [0.55, -0.19, 0.59]}
placement:
  offset_lower: [-0.05, -0.05, 0.0]
  offset_upper: [0.05, 0.05, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
# With the three bowls: diameters 24-34 cm, heights 6.9-11.1 cm.
size:
  scale_lower: 0.92
  scale_upper: 1.06
seeds: [0, 1, 2, 3, 4]
strategies: [greedy]
