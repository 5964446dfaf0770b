# Faults on the cylinder robot (issue 14): box_greedy's box, placed within
# +-3 cm and at any yaw, 5 seeds, 6 m each (as robust_cylinder_paper), with no
# fault, each fault of docs/reliability.md alone, and all of them at once.
# The rates (the sweep report's three criteria, plus summary.faults in each
# run.json: time to regain contact after the push, the GP's condition
# number, the commanded joint torque over its effort limit) are in
# docs/reliability.md.
#   drake-tactile sweep sweeps/faults_cylinder.yaml --out out/sweeps/faults_cylinder
name: faults_cylinder
scenario: box_greedy
set: ["stop.max_travel=6.0"]
placement:
  offset_lower: [-0.03, -0.03, 0.0]
  offset_upper: [0.03, 0.03, 0.0]
  yaw_lower: 0.0
  yaw_upper: 6.283185
seeds: [0, 1, 2, 3, 4]
strategies: [greedy]
overrides:
  faults:
    - {}
    - {force_noise_std: 0.3}
    - {point_noise_std: 0.003}
    - {dropout_fraction: 0.05, dropout_duration: 0.02}
    - {spurious_fraction: 0.05}
    - {push_force: [0.0, 0.0, 30.0], push_start: 8.0}
    - {nudge_offset: [0.02, 0.0, 0.0], nudge_time: 10.0}
    - {force_noise_std: 0.3, point_noise_std: 0.003, dropout_fraction: 0.05,
       spurious_fraction: 0.05, push_force: [0.0, 0.0, 30.0], push_start: 8.0,
       nudge_offset: [0.02, 0.0, 0.0], nudge_time: 10.0}
