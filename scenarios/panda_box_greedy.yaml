# A Franka Panda from its own description (example-robot-data's panda.urdf;
# `pip install -e '.[robots]'`, which `make` does) explores a 16 x 16 x 10 cm
# box on the floor in front of it: robot.kind "arm" (drake_tactile/robots/arm.py
# derives the chain, the limits, the start posture and the gains from the
# model). What the robot knows before it touches: the floor (z = 0), its
# reach, and that the object lies ahead (+x).
name: panda_box_greedy
seed: 0
object:
  shape: box
  size: [0.16, 0.16, 0.10]
  on_support: true
  # The box's centre; it stands on the floor.
  position: [0.5, 0.0, 0.05]
robot:
  kind: arm
  model: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  base_link: panda_link0
  # The flange; the probe's centre 10 cm beyond it along its z axis.
  tip_link: panda_link8
  probe: {radius: 0.02, offset: [0.0, 0.0, 0.10], mass: 0.05}
  # 33 cm ahead of the base, 6 cm above the floor (the probe's radius and
  # 4 cm), pointing down; the object lies along +x.
  initial_tip_position: [0.33, 0.0, 0.06]
  tip_pointing: [0.0, 0.0, -1.0]
  approach_direction: [1.0, 0.0, 0.0]
  # From the floor: the probe's radius + 2.5 cm; the upper limit is the
  # arm's comfortable reach, not the object.
  min_tip_height: 0.045
  max_tip_height: 0.40
strategy:
  kind: greedy
  acquisition: variance
  alpha: 0.04
# The PR2's options for objects it has not seen (docs/controller.md
# section 7), unchanged: they kept the Panda in contact on this box
# (contact 96 %, largest force 3.9 N over 2 m; docs/decisions.md).
controller:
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
  # The probe's centre beside each contact, as the PR2 does.
  tip_free_space_in_contact: true
  # The arm's reachable region in front of it, above the floor.
  workspace_lower: [0.2, -0.3, 0.02]
  workspace_upper: [0.8, 0.3, 0.4]
  surface_resolution: 0.01
  surface_period: 2.0
  # The final surface at the length scale the data make most likely; the
  # exploration keeps l = 0.2 m (docs/decisions.md, "The final surface's
  # length scale").
  refit_length_scales: [0.2, 0.17, 0.14, 0.12, 0.1, 0.085, 0.07]
  # Only the parts of the learned surface a contact came within 5 cm of:
  # with many contacts on an object this small the mean also crosses zero
  # at the workspace's face by the arm, 20 cm from any contact (U 7x the
  # touched part's; docs/decisions.md, "Parts no contact came near").
  touched_part_radius: 0.05
stop:
  max_travel: 2.0
  max_sim_time: 120.0
