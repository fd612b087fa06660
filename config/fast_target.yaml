# A fast target outside Table I: vmax_1 = 0.45 m/s, 90 % of the pursuer's speed,
# that copies the pursuer's heading (model mimic); gamma = 0.02 1/s, d0 = 4 m,
# v* = gamma * delta = 0.02 m/s < vmax_2 - vmax_1. The paper's conditions hold
# (check: exit 0), but at 50 Hz the sampled loop with finite differences holds a
# steady offset well beyond 0.1 m: `check` says so in its sampled-loop verdict.
# config/fast_target_200hz.yaml is the same case with a 200 Hz sensor.
/**/pursuer:
  ros__parameters:
    d0: 4.0
    speed: 0.5
    max_turn_rate: 1.0
    gamma: 0.02
    delta: 1.0
    estimator: finite_difference
    range_noise_std: 0.01
    range_qos: reliable
    frame_id: pursuer/base_link
    target:
      max_speed: 0.45
      max_turn_rate: 0.1
      max_accel: 0.0
/**/target_sim:
  ros__parameters:
    model: mimic
    max_speed: 0.45
    max_turn_rate: 0.1
    max_accel: 0.0
    initial_x: -50.0
    initial_y: 0.0
    initial_theta: 3.141592653589793
    initial_speed: 0.45
/**/plant:
  ros__parameters:
    initial_x: 0.0
    initial_y: 0.0
    initial_theta: 0.0
    max_speed: 0.5
    max_turn_rate: 1.0
    duration: 3000.0
    range_qos: reliable
    markers:
      d0: 4.0
    sensor:
      rate: 50.0
      noise_std: 0.0
