# The paper's box standing on a floor instead of floating: the variance
# gradient pulls the robot toward the unseen underside, and the range
# restriction (31)-(32) keeps the exploration above z_limit.
name: box_floor_greedy
seed: 0
object:
  shape: box
  size: [0.5, 0.5, 0.25]
  position: [0.0, 0.0, 0.125]
  on_support: true
robot:
  kind: cylinder
  initial_tip_position: [0.05, -0.42, 0.15]
  approach_direction: [0.0, 1.0, 0.0]
strategy:
  kind: greedy
  acquisition: variance
  alpha: 0.04
  z_limit: 0.04
  z_penalty: 100.0
gp:
  workspace_lower: [-0.45, -0.45, -0.05]
  workspace_upper: [0.45, 0.45, 0.45]
  surface_resolution: 0.025
  surface_period: 2.0
stop:
  max_travel: 8.0
  max_sim_time: 400.0
controller:
  # The joints' velocity damping in the plant, which Drake's discrete
  # solver integrates implicitly (docs/decisions.md): with the damping
  # computed explicitly at 1 kHz the wrist's light roll-yaw mode near
  # gimbal lock spins up and the torques commanded exceed the effort limits.
  implicit_joint_damping: true
sensor:
  # A contact counts once the force has stayed above the threshold 5 ms
  # (docs/decisions.md): a noisy force reading then cannot make a
  # phantom first contact in free space.
  contact_confirm_time: 0.005
