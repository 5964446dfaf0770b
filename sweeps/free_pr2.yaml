# Objects that rest instead of being welded (object.free): robust_pr2's
# bowls, box and pot, free on the table, at three masses and two
# frictions, placed within +-5 cm at any yaw, explored as the flagship
# (pr2_bowl_greedy, its shipped 3 N limit) for 2 m each. The report's "Free
# objects" section says how often the object stayed within 5 mm and 2 deg.
# Results: docs/results.md.
#   drake-tactile sweep sweeps/free_pr2.yaml --out out/sweeps/free_pr2 --workers 2
name: free_pr2
scenario: pr2_bowl_greedy
set: ["stop.max_travel=2.0"]
objects:
  - {shape: salad_bowl, diameter: 0.32, height: 0.075, position: [0.55, -0.19, 0.52], free: true}
  - {shape: salad_bowl, diameter: 0.30, height: 0.09, position: [0.55, -0.19, 0.52], free: true}
  - {shape: salad_bowl, diameter: 0.26, height: 0.105, position: [0.55, -0.19, 0.52], free: true}
  - {shape: box, size: [0.20, 0.15, 0.10], on_support: true, position: [0.55, -0.19, 0.57], free: true}
  - {shape: cylinder, radius: 0.11, height: 0.14, on_support: true, position: [0.55, -0.19, 0.59], free: true}
placement:
  offset_lower: [-0.05, -0.05, 0.0]
  offset_upper: [0.05, 0.05, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
seeds: [0]
strategies: [greedy]
# The issue's range: 0.5-3 kg, friction 0.3-0.8 against the table.
overrides:
  object.mass: [0.5, 1.5, 3.0]
  object.friction: [0.3, 0.8]
