# The paper's PR2 experiment (section VII-B.1, Figs. 1 and 4): greedy
# exploration of a 30 cm x 9 cm salad bowl on a table with a red ball end
# effector, variance acquisition (9) with the range restriction (31)-(32).
# The robot's settings are the PR2's one set for objects it has not seen
# (sweeps/robust_pr2.yaml runs them on other bowls, a box and a pot); the
# bowl is the paper's, the one thing here the robot does not know.
name: pr2_bowl_greedy
seed: 0
object:
  shape: salad_bowl
  diameter: 0.30
  height: 0.09
  # Centre of the bowl's foot on the table top (table top at 0.52 m, rim at 0.61 m).
  position: [0.55, -0.19, 0.52]
robot:
  kind: pr2
  torso_height: 0.10
  base_position: [0.0, 0.0, 0.0]
  # What the robot knows before it touches (issue 12; docs/decisions.md,
  # "Robustness on objects it has not seen"): the object is somewhere ahead
  # (+x) on the table. The start is the near edge of the arm's comfortable
  # reach pointing down (x 0.30; at 0.28 the elbow is inside its joint-limit
  # band), the ball's lowest point at z_limit.
  initial_tip_position: [0.30, -0.19, 0.59]
  approach_direction: [1.0, 0.0, 0.0]
  # From the table top (0.52 m): its height + the ball radius + 2.5 cm; the
  # upper limit is the arm's reach, not the bowl's rim.
  min_tip_height: 0.575
  max_tip_height: 0.80
sensor:
  # The PR2 inferred contact from its wrist force exceeding 1 N.
  mode: wrist_force
  force_threshold: 1.0
strategy:
  kind: greedy
  acquisition: variance
  alpha: 0.04
  z_limit: 0.56
  z_penalty: 100.0
controller:
  # Contact-keeping velocity reference (11), 7 cm/s instead of the default
  # 5: a larger pressing demand (the limit-force law still caps the force),
  # meant to bring the ball back sooner after the light touches that cost
  # contact. Chosen on sweeps/robust_pr2.yaml (26 cases, 2026-12-22, with
  # the limit-force gain 40): all three criteria in 18 of 26 with 0.07, 17
  # with 0.06 and with 0.05; contact >= 90 % in 23, 20 and 19; 0.03 lost
  # contact (docs/decisions.md, "The push's speed on the PR2").
  push_speed: 0.07
  # Hold the ball's coordinate along n where it is in the IK's position
  # solve (18) (tasks.contact_velocity_task): left free, as in the paper,
  # the pointing task's pull against the weak posture regulariser moved
  # the reference q* 5-19 cm along n and back between consecutive IK steps,
  # and the ball met the object at 20 cm/s (traced; docs/decisions.md,
  # "Holding the ball's normal coordinate in the position solve"). On
  # sweeps/robust_pr2.yaml (2026-12-22): all three criteria in 23 of 26
  # against 20, worst force 3.80 N against 7.00 N, contact >= 90 % in all
  # (24 of 26 with the 300 s budget below).
  normal_hold_weight: 1.0
  # Blend the measured contact-force direction into the task normal: the GP
  # normal near the thin rim is poor. Measured (3 m): with 0.5 and the
  # shorter step the ball stayed on the outer wall (without: it climbed
  # over the rim to the inner floor, max force 38 N, contact 85 %).
  measured_normal_weight: 0.5
  # Shorter sideways reference step (16): ~3 cm/s sliding instead of ~4-6;
  # contact 94 %, p99 force 3.4 N (0.015 crawled at 0.8 cm/s).
  max_step: 0.02
  # Compliance weight gamma of (22) below 1: the arm keeps 20 % of its
  # stiffness along p = J^T n. With gamma = 1 the flaring outer wall (normal
  # 20-35 deg below horizontal) pushed the fully compliant ball down the
  # wall through the height band onto the table (9.8 N at 1.2 s); with 0.8
  # (greedy, 150 s): max 6.5 N, contact 97 %, ball kept on the outer wall.
  compliance: 0.8
  # Proportional part of the limit-force law (N of pull per N above the
  # limit). First 40 for the heavier arm (3 m on the tuned bowl, one run:
  # max force 6.5 -> 4.6 N); 50 with the 7 cm/s push, chosen on
  # sweeps/robust_pr2.yaml (2026-12-22): all three criteria in 20 of 26
  # against 18 with 40, the force criterion in 23 against 22, the pot's
  # five cases all within 1.5x the limit (docs/decisions.md).
  limit_force_proportional_gain: 50.0
  # The options for objects it has not seen (docs/controller.md section 7):
  # a 1 kHz wall at the height limits, the push back to the last contact
  # after lift-off, and the strategy's step and the push levelled at the
  # height limits.
  height_wall_stiffness: 2000.0
  height_wall_damping: 50.0
  lost_contact_normal: true
  slide_along_height_limits: true
  level_push_at_height_limits: true
gp:
  # In contact the tip centre goes in too, with target 1: the ball hardly
  # ever leaves the bowl, and without free-space points beside the wall the
  # GP cannot tell its outside from its inside (docs/decisions.md, "The tip
  # centre beside each contact").
  tip_free_space_in_contact: true
  # Surface extraction box: the arm's reachable region above the range
  # restriction (2 cm below z_limit), not a box fitted round the bowl.
  workspace_lower: [0.25, -0.55, 0.54]
  workspace_upper: [0.85, 0.15, 0.80]
  surface_resolution: 0.01
  surface_period: 2.0
stop:
  max_travel: 3.0
  # A time budget, not a property of the object: long enough for 3 m. With
  # the normal hold the ball slides about 30 % slower (1.8 cm/s of travel
  # per simulated second over robust_pr2's cases, 2.7 without), and at 200 s eight of
  # its 26 cases stopped short of 3 m; at 300 s every case reaches 3 m
  # (the slowest at 288 s) and 24 of 26 meet all three criteria, 23 at
  # 200 s (2026-12-22, docs/results.md). The flagship ends at 3 m in 121 s.
  max_sim_time: 300.0
viewer:
  # In front of the robot (+x, the bowl's side away from the shoulder) and
  # to its right, 26 degrees above the bowl's middle: the arm reaches in
  # from behind and above the bowl, so the bowl, the learned surface and
  # the ball are in view; the default camera, this direction but half as
  # far, had the forearm fill the top of the picture (checked on headless
  # Chromium screenshots of meshcat.html, at 0.5 s and at 12 s).
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
