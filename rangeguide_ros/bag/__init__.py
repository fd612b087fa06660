"""
rosbag2 (MCAP storage) I/O without ROS: write, read, repair, and metadata.yaml.

Bags are rosbag2 directories: ``metadata.yaml`` (version 9) and one ``.mcap``
file, serialization ``cdr``, Jazzy message definitions from rosbags'
typestore. Nothing here imports rclpy.
"""
