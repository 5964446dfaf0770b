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
  # The ball's centre between the lower wall band and just above the rim
  # (0.61 m): higher, the ascent of (30) leads over the rim into the bowl.
  # Fragile: 0.61 and 0.625 found no goal where 0.615 finds both.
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
  # Half the measured contact-force direction in the task normal (the GP's
  # normal near the thin rim is poor).
  measured_normal_weight: 0.5
  # As in pr2_bowl_greedy: a 2 cm sideways step, 20 % of the arm's
  # stiffness kept along J^T n, the limit-force pull 40 N per N (without
  # them the ball lost contact in 36 % of the samples and found no goal).
  max_step: 0.02
  compliance: 0.8
  limit_force_proportional_gain: 40.0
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
  # In front of the robot and to its right, 26 degrees above the bowl: the
  # bowl, the learned surface and the ball stay in view of the arm.
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
