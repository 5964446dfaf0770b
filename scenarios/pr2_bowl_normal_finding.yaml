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
  # Workspace limit task: the ball centre stays above the lower wall band.
  min_tip_height: 0.575
sensor:
  mode: wrist_force
  force_threshold: 1.0
strategy:
  kind: greedy
  acquisition: normal_finding
  desired_normals: [[0.0, -1.0, 0.1], [0.0, 1.0, 0.1]]
  converged_value: 0.95
  converged_time: 1.0
  alpha: 0.04
  z_limit: 0.56
  z_penalty: 100.0
controller:
  # Blend the measured contact-force direction into the task normal (the
  # GP normal near the thin rim is poor); with it the arm kept moving
  # (2.9 m in 90 s; the lead's runs without it: 0.6-0.9 m, stuck at the
  # near rim).
  measured_normal_weight: 0.5
  # (compliance 0.8, which helps the greedy run, made this one worse: goal 1
  # after 2.9 m with a 77 deg error, 27 N peak; kept at gamma = 1.)
gp:
  # As in pr2_bowl_greedy: the reachable region above z_limit - 2 cm.
  workspace_lower: [0.35, -0.39, 0.54]
  workspace_upper: [0.75, 0.01, 0.68]
  surface_resolution: 0.01
  surface_period: 2.0
stop:
  max_travel: 3.0
  max_sim_time: 200.0
