"""
Parameters: declared once, read from params files with limits, turned into core objects.

``param_spec`` (the table), ``params_file`` (files, flattened), ``safeyaml`` (YAML
with limits), ``pursuer_config`` (the pursuer's configuration) and ``scenario``
(params files to core objects). No rclpy.
"""
