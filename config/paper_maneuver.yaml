# Table I of Matveev, Teimoori & Savkin (CDC 2009), manoeuvring target, Fig. 2-3:
# target at vmax_1 = 0.15 m/s (constant: amax_1 = 0) turning with
# u_1(t) = umax_1 sin(2 pi t / 30 s), umax_1 = 0.5 rad/s; v_star = 0.25 m/s.
# Ideal range sensor at 50 Hz.
/**/pursuer:
  ros__parameters:
    d0: 2.0
    speed: 0.5
    max_turn_rate: 1.0
    gamma: 0.3
    delta: 0.83
    estimator: kalman_turn   # the default: a Kalman filter that knows its own turning
    range_noise_std: 0.01   # ideal sensor: the small noise the estimator assumes
    range_qos: reliable   # lockstep simulated time needs every range delivered
    frame_id: pursuer/base_link   # the simulated pursuer's body frame (the plant's)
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
      rate: 50.0
      noise_std: 0.0
/**/recorder:
  ros__parameters:
    flush_period: 5.0     # [s] steady time between chunk flushes: larger chunks compress better
    # what make bags records and sim.launch.py record:= records (cmd_vel is left out:
    # guidance/command carries the same command with its stamp; /clock too: log times are
    # simulated time); truth, the poses and markers are what the Foxglove layout shows;
    # guidance/events is what the pursuer consumed: regress replays it exactly
    topics: [range, pursuer/odom, target/odom, truth, pursuer/pose, target/pose, markers,
             guidance/state, guidance/command, guidance/events]
