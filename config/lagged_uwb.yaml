# Beyond the paper's ideal plant: the Table I manoeuvring target seen through a
# UWB-like range (sigma = 0.05 m at 20 Hz) by a base whose drives lag (0.1 s,
# bounded accelerations) and whose wheel odometry drifts (3 % speed scale, 0.01 rad/s
# gyro bias, noise). The pursuer takes its own turn rate from that odometry
# (ego_motion: odometry; the trio and launch/sim.launch.py connect its `odom` to
# pursuer/wheel_odom) and is told the turn lag. Boundary layer with its conditional
# integrator: the documented setting against chattering (docs/estimation.md).
/**/pursuer:
  ros__parameters:
    d0: 2.0
    speed: 0.5
    max_turn_rate: 1.0
    gamma: 0.3
    delta: 0.83
    estimator: kalman_turn
    ego_motion: odometry    # the robot's own odometry, not its commands
    turn:
      actuator_lag: 0.1     # the base's turn-rate time constant [s]
    boundary_layer: 0.3     # [m/s]: sat(sigma / phi) instead of sgn(sigma)
    layer_integral: 3.0     # [1/s]: removes the offset sat() leaves while circling
    range_qos: reliable     # lockstep simulated time needs every range delivered
    frame_id: pursuer/base_link
    range_noise_std: 0.05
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
      d0: 2.0
      period: 1.0
    sensor:
      rate: 20.0
      noise_std: 0.05
    actuator:
      speed_lag: 0.1
      turn_lag: 0.1
      max_accel: 1.0
      max_turn_accel: 10.0
    odometry:
      rate: 50.0
      scale_error: 0.03
      gyro_bias: 0.01
      speed_noise: 0.005
      turn_noise: 0.01
