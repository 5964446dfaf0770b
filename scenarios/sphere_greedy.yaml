# Greedy exploration (28) of a 15 cm sphere in free space with the 6-DoF
# cylinder robot: a curved object, where the 100 Hz GP normal matters.
name: sphere_greedy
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
  acquisition: variance
  alpha: 0.04
gp:
  workspace_lower: [-0.3, -0.3, -0.3]
  workspace_upper: [0.3, 0.3, 0.3]
  surface_resolution: 0.015
  surface_period: 2.0
stop:
  max_travel: 3.0
  max_sim_time: 200.0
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
