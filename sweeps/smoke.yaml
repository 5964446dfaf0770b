# A sweep small enough for the test suite: one object, two strategies, two
# seeds, 0.3 m each (tests/test_sweep.py).
name: smoke
scenario: sphere_greedy
set: ["stop.max_travel=0.3", "gp.surface_period=0.4"]
objects:
  - {shape: sphere, radius: 0.12}
placement:
  offset_lower: [-0.02, -0.02, -0.02]
  offset_upper: [0.02, 0.02, 0.02]
  yaw_lower: 0.0
  yaw_upper: 6.283185
size:
  scale_lower: 0.9
  scale_upper: 1.1
seeds: [0, 1]
strategies: [greedy, random]
