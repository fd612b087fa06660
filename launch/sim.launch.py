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

The arguments: ``params_file``: a params file with the pursuer, target_sim and plant sections
(default: the installed ``config/paper_maneuver.yaml``);
``record``: a new bag directory (relative to the working directory) to record to,
with the topics and flush period of the params file's recorder section; empty
(the default): no recorder. The value is a path, compared as text, never
evaluated.

With a recorder the lockstep plant starts only once the recorder has subscribed
every topic it records (``wait_for_recorder``), so the bag holds every message
from the first step. The launch ends by itself when the plant has simulated its
``duration``: the other nodes then get SIGINT and exit 0, the recorder finishing
its bag. Runs on a native Jazzy install (launch and launch_ros are not on PyPI);
without one, ``trio`` runs the same nodes in one process.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, NotEqualsSubstitution, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments, the three nodes (four with the recorder) and the end."""
    params = LaunchConfiguration('params_file')
    record = LaunchConfiguration('record')
    recording = NotEqualsSubstitution(record, '')    # 'true' / 'false', as text
    sim_time = {'use_sim_time': True}
    plant = Node(package='rangeguide_ros', executable='plant', name='plant', output='screen',
                 parameters=[params, sim_time, {
                     'wait_for_recorder': ParameterValue(recording, value_type=bool)}])
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='params file with all three sections',
            default_value=PathJoinSubstitution([FindPackageShare('rangeguide_ros'), 'config',
                                                'paper_maneuver.yaml'])),
        DeclareLaunchArgument('record', default_value='',
                              description='new bag directory to record to (empty: none)'),
        Node(package='rangeguide_ros', executable='pursuer', name='pursuer', output='screen',
             parameters=[params, sim_time],
             remappings=[('odom', 'pursuer/wheel_odom')]),   # its own (wheel) odometry
        Node(package='rangeguide_ros', executable='target_sim', name='target_sim',
             output='screen', parameters=[params, sim_time]),
        plant,
        Node(package='rangeguide_ros', executable='recorder', name='recorder', output='screen',
             parameters=[params, sim_time, {'path': record}], condition=IfCondition(recording)),
        # the plant exits when it has simulated `duration`: the run, and the launch, end
        RegisterEventHandler(OnProcessExit(target_action=plant, on_exit=[
            EmitEvent(event=Shutdown(reason='the plant finished the run'))])),
    ])
