# The paper's PR2 normal-finding experiment (section VII-B.2, Fig. 5): the
# normal-finding acquisition (30) with the greedy strategy, first
# n_d1 = (0, -1, 0.1), then, once found, n_d2 = (0, 1, 0.1).
name: pr2_bowl_normal_finding
seed: 0
object:
  shape: salad_bowl
  diameter: 0.30
  height: 0.09
  position: [0.55, -0.19, 0.52]
robot:
  kind: pr2
  torso_height: 0.10
  initial_tip_position: [0.36, -0.19, 0.585]
  approach_direction: [1.0, 0.0, 0.0]
  # Workspace limit task: the ball centre stays above the lower wall band
  # and below the rim top (0.61 m). Without the upper limit the steepest
  # ascent of (30) led over the rim into the bowl (the inner wall's normals
  # point the other way) and the ball stalled on the inner floor against
  # the lower limit; 0.605 or 0.60 squeezed the ball into a 1 cm band.
  # Fragile: with the settings below, 0.61 and 0.625 found no goal (one
  # run each) where 0.615 found both.
  min_tip_height: 0.575
  max_tip_height: 0.615
sensor:
  mode: wrist_force
  force_threshold: 1.0
strategy:
  kind: greedy
  acquisition: normal_finding
  desired_normals: [[0.0, -1.0, 0.1], [0.0, 1.0, 0.1]]
  # cos(10 deg): found when the GP normal stays within 10 deg of n_d for 1 s.
  converged_value: 0.985
  converged_time: 1.0
  alpha: 0.04
  z_limit: 0.56
  z_penalty: 100.0
controller:
  # Blend the measured contact-force direction into the task normal (the
  # GP normal near the thin rim is poor).
  measured_normal_weight: 0.5
  # As in pr2_bowl_greedy (see there): 2 cm sideways step, 20 % of the
  # arm's stiffness kept along p = J^T n, limit-force k_p 40. Measured
  # (one run each, 3 m budget): with them, contact in 95 % of the samples
  # and goal 1 found after 0.36 m; without them (upper limit 0.605) the
  # ball lost contact in 36 % of the samples and found no goal.
  max_step: 0.02
  compliance: 0.8
  limit_force_proportional_gain: 40.0
  # No low-pass on the force the limit-force law reads. It had one (5 ms)
  # while the wrist reading still carried the ball's m a: after goal 1 the
  # arm fell into a 500 Hz limit cycle off the bowl (reading +-6.5 N, no
  # contact in the plant). With the reading compensated for the ball's
  # inertia (measured, one run each): without the filter both goals found,
  # goal 2 after 1.25 m and 99 s, largest force 4.1 N, real-time factor
  # 1.01-1.04; with it goal 2 after 1.54 m and 142 s, 8.3 N, 0.95.
gp:
  # As in pr2_bowl_greedy: the reachable region above z_limit - 2 cm.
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
