# The paper's PR2 experiment (section VII-B.1, Figs. 1 and 4): greedy
# exploration of a 30 x 9 cm salad bowl on a table with a red ball on the
# right arm, variance acquisition (9) with the range restriction (31)-(32).
# The robot's settings are its one set for objects it has not seen
# (sweeps/robust_pr2.yaml runs them on other bowls, a box and a pot); how
# each value was chosen: docs/decisions.md, "Options tried on the sweeps".
name: pr2_bowl_greedy
seed: 0
object:
  shape: salad_bowl
  diameter: 0.30
  height: 0.09
  # Centre of the bowl's foot on the table top (0.52 m; rim at 0.61 m).
  position: [0.55, -0.19, 0.52]
robot:
  kind: pr2
  torso_height: 0.10
  base_position: [0.0, 0.0, 0.0]
  # The near edge of the arm's comfortable reach, pointing down, the ball's
  # lowest point at z_limit; the object lies somewhere ahead (+x).
  initial_tip_position: [0.30, -0.19, 0.59]
  approach_direction: [1.0, 0.0, 0.0]
  # From the table top: its height + the ball's radius + 2.5 cm; the upper
  # limit is the arm's reach, not the bowl's rim.
  min_tip_height: 0.575
  max_tip_height: 0.80
sensor:
  # Contact from the wrist's force/torque above 1 N, as on the real PR2.
  mode: wrist_force
  force_threshold: 1.0
strategy:
  kind: greedy
  acquisition: variance
  alpha: 0.04
  # The paper's range restriction: no exploration below 0.56 m.
  z_limit: 0.56
  z_penalty: 100.0
controller:
  # Contact push (11) at 7 cm/s: the ball returns sooner after a light touch.
  push_speed: 0.07
  # The ball's coordinate along n held in the IK's position solve (18): the
  # reference no longer jumps along n between IK steps.
  normal_hold_weight: 1.0
  # Half the measured contact-force direction in the task normal: the GP's
  # normal near the thin rim is poor.
  measured_normal_weight: 0.5
  # A 2 cm sideways reference step (16): about 3 cm/s of sliding.
  max_step: 0.02
  # The compliance weight gamma of (22): the arm keeps 20 % of its stiffness
  # along J^T n, so the flaring wall cannot push the ball onto the table.
  compliance: 0.8
  # The limit-force law's pull per newton above the limit.
  limit_force_proportional_gain: 50.0
  # The options for objects it has not seen (docs/controller.md section 7):
  # a 1 kHz wall at the height limits, the push back to the last contact
  # after lift-off, the step and the push levelled at the height limits.
  height_wall_stiffness: 2000.0
  height_wall_damping: 50.0
  lost_contact_normal: true
  slide_along_height_limits: true
  level_push_at_height_limits: true
gp:
  # The tip centre beside each contact (target 1), so the GP tells the
  # wall's outside from its inside.
  tip_free_space_in_contact: true
  # Surface extraction: the arm's reachable region above the range
  # restriction (2 cm below z_limit), not a box round the bowl.
  workspace_lower: [0.25, -0.55, 0.54]
  workspace_upper: [0.85, 0.15, 0.80]
  surface_resolution: 0.01
  surface_period: 2.0
  # The final surface at the length scale the data make most likely; the
  # exploration keeps l = 0.2 m (docs/decisions.md, "The final surface's
  # length scale").
  refit_length_scales: [0.2, 0.17, 0.14, 0.12, 0.1, 0.085, 0.07]
stop:
  max_travel: 3.0
  # A time budget long enough for 3 m on every robust_pr2 case (the slowest
  # needs 288 s); the flagship ends at 3 m in 121 s.
  max_sim_time: 300.0
viewer:
  # In front of the robot and to its right, 26 degrees above the bowl: the
  # bowl, the learned surface and the ball stay in view of the arm.
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
