# Table I of Matveev, Teimoori & Savkin (CDC 2009), steady target, Fig. 1(a):
# v_star = gamma * delta = 0.3 * 0.83 = 0.25 m/s. Ideal range sensor at 50 Hz.
# Every node reads its own section; start each with
#   ros2 run rangeguide_ros <node> --ros-args --params-file <this file>
/**/pursuer:
  ros__parameters:
    d0: 2.0               # desired range [m]
    speed: 0.5            # vmax_2 [m/s]
    max_turn_rate: 1.0    # umax_2 [rad/s]
    gamma: 0.3            # [1/s]
    delta: 0.83           # [m]
    estimator: kalman_turn   # the default: a Kalman filter that knows its own turning
    range_noise_std: 0.01   # ideal sensor: the small noise the estimator assumes
    range_qos: reliable   # lockstep simulated time needs every range delivered
    frame_id: pursuer/base_link   # the simulated pursuer's body frame (the plant's)
    target:               # bounds the pursuer assumes of the target (for the checks)
      max_speed: 0.0
      max_turn_rate: 0.0
      max_accel: 0.0
/**/target_sim:
  ros__parameters:
    model: stationary
    max_speed: 0.0
    max_turn_rate: 0.0
    max_accel: 0.0
    initial_x: -12.0
    initial_y: 0.0
    initial_theta: 3.141592653589793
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
