# A starting point for a real robot: a UWB (or acoustic) ranging driver publishing
# sensor_msgs/Range on `range`, a differential-drive base taking commands on `cmd_vel`.
# Start it with launch/follow.launch.py (README "On a robot"). Tune d0, speed and the
# gains to your robot, then run `check` on this file: it tells whether the paper's
# conditions hold for the target bounds below.
/**/pursuer:
  ros__parameters:
    d0: 2.0                 # follow at 2 m [m]
    speed: 0.3              # constant forward speed vmax_2 [m/s]: well below the base's limit
    max_turn_rate: 1.0      # umax_2 [rad/s]: what the base turns at without slipping
    gamma: 0.3              # [1/s]
    delta: 0.5              # [m]: v* = gamma * delta = 0.15 m/s approach speed
    # The default estimator also uses the robot's own turning, taken from its odometry
    # (nav_msgs/Odometry on `odom`: wheel or visual odometry of THIS robot; launch
    # argument odom_topic). Tell it the base's turn-rate time constant if you know it.
    # Noise as typical UWB ranging; if the driver fills Range.variance, that is used.
    estimator: kalman_turn
    ego_motion: odometry
    turn:
      actuator_lag: 0.0     # [s]: 0 holds the measured turn rate between odometry samples
    range_noise_std: 0.10
    range_noise_from_variance: true
    range_qos: sensor_data  # best effort: receives best-effort AND reliable drivers
    range_publishers: 1     # a second publisher on range is taken as spoofing: stop
    range_timeout: 0.5      # no accepted reading for 0.5 s of steady time: stop
    timeout_action: stop    # stop, not circle, on a real robot
    max_future: 0.2         # stamps more than 0.2 s ahead of this computer's clock are refused
    cmd_vel_stamped: true   # the Jazzy diff_drive_controller takes TwistStamped
    cmd_vel_stamp: now      # its cmd_vel_timeout (0.5 s) then times the command, not the
                            # reading (whose age range_timeout judges)
    frame_id: base_link     # the robot's body frame (gets the namespace: robot1/base_link)
    target:                 # what the target can do (for the checks and the outlier gate)
      max_speed: 0.1        # vmax_1 [m/s]: a walking person stepping around slowly
      max_turn_rate: 0.5    # umax_1 [rad/s]
      max_accel: 0.0        # amax_1 [m/s^2]
