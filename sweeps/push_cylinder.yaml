# Find the normal, then push, on the cylinder robot (cylinder_floor_push):
# upright cylinders of 10-14 cm radius resting free on the floor, placed
# within +-3 cm at any yaw, scaled 0.85-1.15, 1 and 2 kg, friction 0.3
# and 0.5 on the floor (at most 9.8 N to slide, under the push's 15 N
# limit), three seeds. The report's "Push" section gives the pass rate (as
# in push_pr2.yaml). Results: docs/results.md.
#   drake-tactile sweep sweeps/push_cylinder.yaml --out out/sweeps/push_cylinder --workers 2
name: push_cylinder
scenario: cylinder_floor_push
include_base: true
objects:
  - {shape: cylinder, radius: 0.12, height: 0.2, on_support: true, position: [0.0, 0.0, 0.1], free: true}
placement:
  offset_lower: [-0.03, -0.03, 0.0]
  offset_upper: [0.03, 0.03, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.85
  scale_upper: 1.15
seeds: [0, 1, 2]
strategies: [greedy]
overrides:
  object.mass: [1.0, 2.0]
  object.friction: [0.3, 0.5]
