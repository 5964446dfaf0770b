# The PR2 bowl scenario as it was tuned on the nominal 30 x 9 cm bowl until
# 2026-12-21 (a start 2 cm from its wall, a height band up to its rim, an
# extraction box fitted round it): no longer shipped (scenarios may state
# nothing taken from the object, issue 12), kept so that the closed-loop
# tests of that configuration (tests/test_pr2_closed_loop.py,
# tests/test_pr2_greedy_run.py) keep their assertions. The shipped
# scenarios/pr2_bowl_greedy.yaml is the object-agnostic set.
name: pr2_bowl_tuned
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
  # Beside the near side of the bowl, below the rim; the prior is "ahead" (+x).
  # Measured (first 6 s): from 0.585 m the first greedy steps led down the
  # flaring wall and squeezed the ball against the table (7.1 N at 1.4 s);
  # from 0.59 m the ball stayed on the wall (largest force 3.5 N).
  initial_tip_position: [0.36, -0.19, 0.59]
  approach_direction: [1.0, 0.0, 0.0]
  # Workspace limit task: the ball centre stays above the lower wall band
  # and below the rim top (0.61 m), as in pr2_bowl_normal_finding. Measured
  # (3 m, wrist reading compensated for the ball's inertia, start at 0.585):
  # with the upper limit 0.615 every 30-degree sector of the bowl was
  # touched, U fell steadily from 1.8 to 0.065 and the Hausdorff distance
  # above z_limit was 7.4 cm; with none the ball climbed over the rim into
  # the bowl, a 60-degree sector was never touched and U rose and fell
  # (0.04 -> 0.26 -> 0.06), Hausdorff 13.3 cm; with 0.62 it got over the
  # rim too (12.7 cm); 0.61 squeezed it into a band where it kept contact
  # in 32 % of the samples.
  min_tip_height: 0.575
  max_tip_height: 0.615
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
  # Proportional part of the limit-force law, twice the default: the arm is
  # heavier than the cylinder robot. Measured (3 m, one run): max force
  # 6.5 -> 4.6 N, contact 97 -> 95 %, final U 0.096 -> 0.017, Hausdorff
  # above z_limit 13.8 -> 11.1 cm, 764 -> 501 points.
  limit_force_proportional_gain: 40.0
gp:
  # Surface extraction box: the reachable region above the range
  # restriction (2 cm below z_limit) around the bowl's placement. With no
  # free-space points beside the wall (the ball stays in contact) the GP
  # zero level set bulges out to the box faces; the larger box
  # [0.30,-0.44,0.50]-[0.80,0.06,0.72] gave U 0.40 / Hausdorff 0.21 on the
  # same data where this one gives 0.16 / 0.15.
  workspace_lower: [0.35, -0.39, 0.54]
  workspace_upper: [0.75, 0.01, 0.68]
  surface_resolution: 0.01
  surface_period: 2.0
stop:
  max_travel: 3.0
  max_sim_time: 200.0
viewer:
  # In front of the robot (+x, the bowl's side away from the shoulder) and
  # to its right, 26 degrees above the bowl's middle: the arm reaches in
  # from behind and above the bowl, so the bowl, the learned surface and
  # the ball are in view; the default camera, this direction but half as
  # far, had the forearm fill the top of the picture (checked on headless
  # Chromium screenshots of meshcat.html, at 0.5 s and at 12 s).
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
