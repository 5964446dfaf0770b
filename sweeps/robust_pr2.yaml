# Robustness of the PR2 (issue 12): salad bowls of other sizes (diameters
# 24-34 cm, heights 7-11 cm) placed within +-5 cm of the nominal spot on the
# table, a box (about 20 x 15 x 10 cm) and a pot-like upright cylinder
# standing on the table; five seeds, greedy, 3 m each. The flagship demo
# (pr2_bowl_greedy as shipped) is case "base"; its settings take nothing
# from the object. Results: docs/results.md.
#   drake-tactile sweep sweeps/robust_pr2.yaml --out out/sweeps/robust_pr2
name: robust_pr2
scenario: pr2_bowl_greedy
include_base: true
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
