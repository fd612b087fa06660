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
The simulation: pursuer, target simulator and plant in lockstep simulated time.

    ros2 launch rangeguide_ros sim.launch.py params_file:=<file> record:=run1

``record`` (a new bag directory) adds the recorder. Runs on a native Jazzy
install (launch and launch_ros are not on PyPI); without one, ``trio`` runs the
same three nodes in one process.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the three nodes (four with the recorder)."""
    params = LaunchConfiguration('params_file')
    record = LaunchConfiguration('record')
    recording = PythonExpression(["'", record, "' != ''"])
    sim_time = {'use_sim_time': True}
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='params file with all three sections',
            default_value=PathJoinSubstitution([FindPackageShare('rangeguide_ros'), 'config',
                                                'paper_maneuver.yaml'])),
        DeclareLaunchArgument('record', default_value='',
                              description='bag directory to record to (empty: none)'),
        Node(package='rangeguide_ros', executable='pursuer', name='pursuer', output='screen',
             parameters=[params, sim_time],
             remappings=[('odom', 'pursuer/wheel_odom')]),   # its own (wheel) odometry
        Node(package='rangeguide_ros', executable='target_sim', name='target_sim',
             output='screen', parameters=[params, sim_time]),
        Node(package='rangeguide_ros', executable='plant', name='plant', output='screen',
             parameters=[params, sim_time], condition=UnlessCondition(recording)),
        # with a recorder the plant waits for two range subscribers before it starts
        Node(package='rangeguide_ros', executable='plant', name='plant', output='screen',
             parameters=[params, sim_time, {'min_range_subscribers': 2}],
             condition=IfCondition(recording)),
        Node(package='rangeguide_ros', executable='recorder', name='recorder', output='screen',
             parameters=[sim_time, {'path': record}], condition=IfCondition(recording)),
    ])
