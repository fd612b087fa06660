"""
Pure guidance core: law, estimators, kinematics, targets, sensor, simulator, metrics.

Nothing in this package imports rclpy; it is plain Python and numpy.
"""
