# Find the normal, then push, on the PR2 (pr2_pot_push): the pot and a
# wider, lower one (26 x 10 cm) resting free on the table, placed within
# +-5 cm at any yaw and scaled 0.92-1.06, 1 and 2 kg, friction 0.3 and 0.5
# on the table (at most 9.8 N to slide, under the push's 15 N limit), two
# seeds. The report's "Push" section gives the pass rate: moved 5 cm +-20 %
# along -n_d, within 15 deg of it, turned less than 15 deg, the force
# within 1.5x the push's limit. Results: docs/results.md.
#   drake-tactile sweep sweeps/push_pr2.yaml --out out/sweeps/push_pr2 --workers 2
name: push_pr2
scenario: pr2_pot_push
include_base: true
objects:
  - {shape: cylinder, radius: 0.11, height: 0.14, on_support: true, position: [0.55, -0.19, 0.59], free: true}
  - {shape: cylinder, radius: 0.13, height: 0.10, on_support: true, position: [0.55, -0.19, 0.57], free: true}
placement:
  offset_lower: [-0.05, -0.05, 0.0]
  offset_upper: [0.05, 0.05, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.92
  scale_upper: 1.06
seeds: [0, 1]
strategies: [greedy]
overrides:
  object.mass: [1.0, 2.0]
  object.friction: [0.3, 0.5]
