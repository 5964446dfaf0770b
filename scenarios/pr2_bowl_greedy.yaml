# The paper's PR2 experiment (section VII-B.1, Figs. 1 and 4): greedy
# exploration of a 30 cm x 9 cm salad bowl on a table with a red ball end
# effector, variance acquisition (9) with the range restriction (31)-(32).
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
  # Beside the near side of the bowl, below the rim; the prior is "ahead" (+x).
  initial_tip_position: [0.36, -0.19, 0.585]
  approach_direction: [1.0, 0.0, 0.0]
  # Workspace limit task: the ball centre stays above the lower wall band.
  min_tip_height: 0.575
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
gp:
  workspace_lower: [0.30, -0.44, 0.50]
  workspace_upper: [0.80, 0.06, 0.72]
  surface_resolution: 0.01
  surface_period: 2.0
stop:
  max_travel: 3.0
  max_sim_time: 200.0
