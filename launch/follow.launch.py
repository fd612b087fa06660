# Copyright 2026 The rangeguide_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Follow a target on a robot: the pursuer alone, with its params file, namespace and remaps.

    ros2 launch rangeguide_ros follow.launch.py namespace:=robot1 \
        range_topic:=/uwb/range cmd_vel_topic:=/diff_drive_controller/cmd_vel

The arguments: ``params_file`` (default: the installed ``config/robot.yaml``),
``namespace``, ``range_topic``, ``cmd_vel_topic``, ``odom_topic`` (remaps of the
pursuer's relative topics), ``cmd_vel_stamped``, ``use_sim_time`` and ``autostart``
(``true`` or ``false``; launch refuses any other value with a message naming the
argument). ``autostart:=true`` (the default) lets the managed pursuer configure and
activate itself; under a lifecycle manager (nav2's ``lifecycle_manager``, or
``ros2 lifecycle set``) give ``autostart:=false``: it then waits inactive, sending
nothing, until activated, and a deactivation sends one stop.
Runs on a native Jazzy install (launch and launch_ros are not on PyPI).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


# a bool argument takes one of these (launch names the argument and these if not)
BOOL = ['true', 'false']


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the pursuer node."""
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='pursuer params file',
            default_value=PathJoinSubstitution([FindPackageShare('rangeguide_ros'), 'config',
                                                'robot.yaml'])),
        DeclareLaunchArgument('namespace', default_value='', description='robot namespace'),
        DeclareLaunchArgument('range_topic', default_value='range',
                              description='the ranging driver topic (sensor_msgs/Range)'),
        DeclareLaunchArgument('cmd_vel_topic', default_value='cmd_vel',
                              description='the base command topic'),
        DeclareLaunchArgument('odom_topic', default_value='odom',
                              description="the robot's own odometry (nav_msgs/Odometry), read "
                              'with ego_motion: odometry'),
        DeclareLaunchArgument('cmd_vel_stamped', default_value='true', choices=BOOL,
                              description='TwistStamped (diff_drive_controller) or Twist'),
        DeclareLaunchArgument('use_sim_time', default_value='false', choices=BOOL,
                              description='follow /clock instead of the system clock'),
        DeclareLaunchArgument('autostart', default_value='true', choices=BOOL,
                              description='the pursuer activates itself (false: it waits for '
                              'a lifecycle manager)'),
        Node(
            package='rangeguide_ros', executable='pursuer', name='pursuer',
            namespace=LaunchConfiguration('namespace'), output='screen',
            parameters=[LaunchConfiguration('params_file'), {
                'cmd_vel_stamped': ParameterValue(LaunchConfiguration('cmd_vel_stamped'),
                                                  value_type=bool),
                'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                               value_type=bool),
                'autostart': ParameterValue(LaunchConfiguration('autostart'), value_type=bool),
            }],
            remappings=[('range', LaunchConfiguration('range_topic')),
                        ('cmd_vel', LaunchConfiguration('cmd_vel_topic')),
                        ('odom', LaunchConfiguration('odom_topic'))]),
    ])
