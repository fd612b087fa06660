"""Evaluation: ``regression`` (bag replay) and ``matrix`` (the scenario matrix). No rclpy."""
