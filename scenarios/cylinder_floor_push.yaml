# Find a normal, then push (the paper's proposal for normal finding, section
# VI-C, taken one step on): the cylinder robot meets an upright cylinder,
# 12 cm radius and 20 cm tall, resting free on the floor (2 kg, friction
# 0.3 on the floor), where its normal is (0, -1, 0), slides 45 deg round
# to n_d = (-1, -1, 0) and pushes the cylinder 5 cm along -n_d under a
# 15 N limit (its friction on the floor: 5.9 N). On a round object -n_d
# points through the axis, so the push hardly turns it. run.json's
# summary.push says how far and which way it went; summary.object_motion
# how much the exploration before it moved it.
name: cylinder_floor_push
seed: 0
object:
  shape: cylinder
  radius: 0.12
  height: 0.2
  position: [0.0, 0.0, 0.1]
  on_support: true
  free: true
  mass: 2.0
  friction: 0.3
robot:
  kind: cylinder
  initial_tip_position: [0.03, -0.27, 0.1]
  approach_direction: [0.0, 1.0, 0.0]
strategy:
  kind: greedy
  acquisition: normal_finding
  desired_normals: [[-1.0, -1.0, 0.0]]
  # In contact, (30) reads the measured normal, as in sphere_normal_finding.
  normal_feedback: contact
  # cos(10 deg) for a second.
  converged_value: 0.985
  converged_time: 1.0
  alpha: 0.04
  # Keep off the floor, as box_floor_greedy does.
  z_limit: 0.04
  z_penalty: 100.0
gp:
  workspace_lower: [-0.3, -0.3, -0.05]
  workspace_upper: [0.3, 0.3, 0.3]
  surface_resolution: 0.015
  surface_period: 2.0
controller:
  # A gentler touch before the push: 2 N, under the 2.9 N that slides a
  # 1 kg cylinder on friction 0.3 (sweeps/push_cylinder.yaml: every object
  # left within 5 mm and 2 deg, against 10 of 13 at 3 N).
  force_limit: 2.0
push:
  distance: 0.05
  force_limit: 15.0
stop:
  max_travel: 3.0
  max_sim_time: 90.0
