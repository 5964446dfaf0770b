# Normal finding (30) with the greedy strategy on a 15 cm sphere, the
# paper's 6-DoF cylinder robot: a quick, convex counterpart of the PR2
# experiment (section VII-B.2). The tip meets the sphere where its normal is
# (0, -1, 0); it then looks for n_d1 (45 deg round the equator) and n_d2
# (45 deg up).
name: sphere_normal_finding
seed: 0
object:
  shape: sphere
  radius: 0.15
  position: [0.0, 0.0, 0.0]
robot:
  kind: cylinder
  initial_tip_position: [0.03, -0.30, 0.02]
  approach_direction: [0.0, 1.0, 0.0]
strategy:
  kind: greedy
  acquisition: normal_finding
  desired_normals: [[1.0, -1.0, 0.0], [0.0, -1.0, 1.0]]
  # In contact, (30) reads the measured normal (the tip centre minus the
  # contact point), not the GP's: with the GP's, the goals were declared
  # where the true normal was 13-28 deg off n_d (sweeps/
  # normal_finding_cylinder.yaml; docs/results.md). "gp" is the paper's.
  normal_feedback: contact
  # cos(10 deg): a goal counts as found once that normal is within 10 deg
  # of n_d for a second.
  converged_value: 0.985
  converged_time: 1.0
  alpha: 0.04
gp:
  workspace_lower: [-0.3, -0.3, -0.3]
  workspace_upper: [0.3, 0.3, 0.3]
  surface_resolution: 0.015
  surface_period: 2.0
stop:
  max_travel: 3.0
  max_sim_time: 60.0
# Unlike the other cylinder scenarios, this one keeps the damping in the
# controller and no debounce (docs/decisions.md): on
# sweeps/normal_finding_cylinder.yaml either option alone or both turned
# 10/10 into 9/10 (ellipsoid_greedy_s0 at 2.00x the shortest path).
