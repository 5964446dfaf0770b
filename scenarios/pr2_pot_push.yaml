# Find the normal, then push (the paper's proposal for normal finding,
# section VI-C, taken one step on): pr2_pot_normal_finding with the pot
# resting free on the table, and a push at the last goal. The ball meets the
# pot's side where the normal is about (-1, 0, 0), finds n_d1 = (-1, -1, 0)
# and n_d2 = (0, -1, 0) as there, then pushes the pot 5 cm along -n_d2
# (+y): -n_d points through a round object's axis, so the push hardly
# turns it. run.json's summary.push says how far and which way the pot went;
# summary.object_motion how much the exploration before it moved it.
name: pr2_pot_push
seed: 0
object:
  shape: cylinder
  radius: 0.11
  height: 0.14
  on_support: true
  position: [0.55, -0.19, 0.59]
  # Resting free on the table: 2 kg, friction 0.5 (9.8 N to slide it, more
  # than the exploration's 2 N limit below, less than the push's).
  free: true
  mass: 2.0
  friction: 0.5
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
  # A gentler touch before the push: 2 N, under the 2.9 N that slides a
  # 1 kg pot on friction 0.3 (sweeps/push_pr2.yaml: 17/17 pushes against
  # 15/17 at 3 N, where the exploration pushed two pots away).
  force_limit: 2.0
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
push:
  # 5 cm along -n_d2 = +y under a 15 N limit.
  distance: 0.05
  force_limit: 15.0
stop:
  max_travel: 1.5
  max_sim_time: 120.0
viewer:
  camera_position: [1.05, -0.75, 0.95]
  camera_target: [0.55, -0.19, 0.58]
