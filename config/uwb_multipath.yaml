# noisy_uwb.yaml's scenario (Table I's manoeuvring target, Fig. 2-3) seen through a
# UWB sensor with multipath: the correlated error model fitted to the shared real run
# (test/data/uwb_lias, 24 tag-anchor pairs, median of calibrate's figures): white
# 0.035 m, a Gauss-Markov part of 0.050 m over 0.7 m of travel, upward spikes up to
# 3 m on 0.5 % of readings (calibrate finds 0.12 % beyond 5 sigma, median of the pairs,
# up to 1 %: the file draws more), at 20 Hz. The sensor is calibrated (offset and scale
# removed: run calibrate on your own sensor and add its range_offset, range_scale).
# The pursuer has the gains docs/estimation.md advises for such errors: a steeper
# chi at the same v* = gamma * delta = 0.249 m/s and a filter whose d'' may move more,
# told the calibrated spread (0.061 m). bench/real_uwb.py runs them on the real streams.
/**/pursuer:
  ros__parameters:
    d0: 2.0
    speed: 0.5
    max_turn_rate: 1.0
    gamma: 1.0
    delta: 0.249
    estimator: kalman_turn   # the default: a Kalman filter that knows its own turning
    range_qos: reliable   # lockstep simulated time needs every range delivered
    frame_id: pursuer/base_link   # the simulated pursuer's body frame (the plant's)
    range_noise_std: 0.061   # the calibrated spread: white and correlated together
    turn:
      accel_noise: 0.01   # d'' may move more than the default 0.001 lets it
    target:
      max_speed: 0.15
      max_turn_rate: 0.5
      max_accel: 0.0
/**/target_sim:
  ros__parameters:
    model: sinusoidal
    max_speed: 0.15
    max_turn_rate: 0.5
    max_accel: 0.0
    initial_x: -12.0
    initial_y: 0.0
    initial_theta: 3.141592653589793
    initial_speed: 0.15
    sinusoidal:
      period: 30.0
      amplitude_fraction: 1.0
      phase: 0.0
/**/plant:
  ros__parameters:
    initial_x: 0.0
    initial_y: 0.0
    initial_theta: 0.0
    max_speed: 0.5
    max_turn_rate: 1.0
    duration: 150.0
    range_qos: reliable
    markers:
      d0: 2.0             # the d0 circle drawn around the true target
      period: 1.0         # [s] of simulated time between marker messages
    sensor:
      rate: 20.0
      noise_std: 0.035            # the white part
      correlated_std: 0.05        # the multipath part, Gauss-Markov
      correlation_length: 0.7     # [m] of travel
      spike_probability: 0.005    # upward spikes
      spike_max: 3.0
/**/recorder:
  ros__parameters:
    flush_period: 5.0     # [s] steady time between chunk flushes: larger chunks compress better
    # what make bags records and sim.launch.py record:= records (cmd_vel is left out:
    # guidance/command carries the same command with its stamp; /clock too: log times are
    # simulated time); truth, the poses and markers are what the Foxglove layout shows;
    # guidance/events is what the pursuer consumed: regress replays it exactly
    topics: [range, pursuer/odom, target/odom, truth, pursuer/pose, target/pose, markers,
             guidance/state, guidance/command, guidance/events]
