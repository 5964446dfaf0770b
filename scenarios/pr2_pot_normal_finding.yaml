# Normal finding (30) on the PR2 with nothing taken from the object (issue
# 12): a pot-like upright cylinder (22 cm x 14 cm) stands somewhere ahead
# (+x) on the table; the ball meets its side where the normal is about
# (-1, 0, 0), then looks for n_d1 = (-1, -1, 0) (45 deg round the side)
# and, once found, n_d2 = (0, -1, 0) (90 deg round). Both lie on the side
# wall, inside the height band the ball can touch. The robot knows the table
# height (min_tip_height, z_limit), its reach (max_tip_height, the GP's
# box) and the direction to the object, as in pr2_bowl_greedy;
# a goal is declared on the measured normal (strategy.normal_feedback).
# Its sweep: sweeps/normal_finding_pr2.yaml.
name: pr2_pot_normal_finding
seed: 0
object:
  shape: cylinder
  radius: 0.11
  height: 0.14
  on_support: true
  position: [0.55, -0.19, 0.59]
robot:
  kind: pr2
  torso_height: 0.10
  # At the near edge of the arm's reach, the ball's lowest point at z_limit.
  initial_tip_position: [0.30, -0.19, 0.59]
  approach_direction: [1.0, 0.0, 0.0]
  # From the table (0.52 m) and the arm's reach, not from the object.
  min_tip_height: 0.575
  max_tip_height: 0.80
sensor:
  mode: wrist_force
  force_threshold: 1.0
strategy:
  kind: greedy
  acquisition: normal_finding
  desired_normals: [[-1.0, -1.0, 0.0], [0.0, -1.0, 0.0]]
  normal_feedback: contact
  # cos(10 deg) for 1 s.
  converged_value: 0.985
  converged_time: 1.0
  alpha: 0.04
  z_limit: 0.56
  z_penalty: 100.0
controller:
  # pr2_bowl_greedy's gains and its options for objects it has not seen
  # (docs/controller.md section 7).
  push_speed: 0.07
  normal_hold_weight: 1.0
  measured_normal_weight: 0.5
  max_step: 0.02
  compliance: 0.8
  limit_force_proportional_gain: 50.0
  height_wall_stiffness: 2000.0
  height_wall_damping: 50.0
  lost_contact_normal: true
  slide_along_height_limits: true
  level_push_at_height_limits: true
gp:
  # As in pr2_bowl_greedy: the tip centre beside each contact.
  tip_free_space_in_contact: true
  # The arm's reachable region above the range restriction.
  workspace_lower: [0.25, -0.55, 0.54]
  workspace_upper: [0.85, 0.15, 0.80]
  surface_resolution: 0.01
  surface_period: 2.0
  # The final surface at the length scale the data make most likely; the
  # exploration keeps l = 0.2 m (docs/decisions.md, "The final surface's
  # length scale").
  refit_length_scales: [0.2, 0.17, 0.14, 0.12, 0.1, 0.085, 0.07]
stop:
  max_travel: 1.5
  max_sim_time: 120.0
viewer:
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
