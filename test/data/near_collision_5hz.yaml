# The near-collision falsify found on the landed code of issue #25 (noisy_uwb.yaml with the
# sensor at 5 Hz, sigma 0.05 m, d0 2 m): kalman_turn's burst detection took a real range step
# for a non-line-of-sight burst and the range fell to 0.254 m at t = 146 s. Written by
# `falsify /tmp/uwb5.yaml --out DIR` (seed 0, default search); its command table
# near_collision_5hz.csv sits beside it (a relative path: relative to this file).
# test_failsafe.py keeps the nearest approach above min_separation.
/**/pursuer:
  ros__parameters:
    d0: 2.0
    speed: 0.5
    max_turn_rate: 1.0
    gamma: 0.3
    delta: 0.83
    estimator: kalman_turn
    range_qos: reliable
    frame_id: pursuer/base_link
    range_noise_std: 0.05
    target:
      max_speed: 0.15
      max_turn_rate: 0.5
      max_accel: 0.0
/**/target_sim:
  ros__parameters:
    model: scripted
    max_speed: 0.15
    max_turn_rate: 0.5
    max_accel: 0.0
    initial_x: 1.474441799401991
    initial_y: -0.14180897106573487
    initial_theta: -0.296026231102009
    initial_speed: 0.15
    scripted:
      path: near_collision_5hz.csv
/**/plant:
  ros__parameters:
    initial_x: 0.0
    initial_y: 0.0
    initial_theta: -0.014535495156909217
    max_speed: 0.5
    max_turn_rate: 1.0
    duration: 150.0
    range_qos: reliable
    markers:
      d0: 2.0
      period: 1.0
    sensor:
      rate: 5.0
      noise_std: 0.05
    seed: 1861692004
