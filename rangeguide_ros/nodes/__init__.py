"""Thin ROS 2 adapters: messages and parameters in, core calls, messages out."""
