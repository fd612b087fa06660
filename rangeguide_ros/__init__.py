"""rangeguide_ros: range-only sliding-mode target following for ROS 2."""
