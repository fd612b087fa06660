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
(default: the installed ``config/paper_maneuver.yaml``); a path that is no file is
refused at once, in one line (before: the pursuer ran on its built-in defaults);
``record``: a new bag directory (relative to the working directory) to record to,
with the topics and flush period of the params file's recorder section; empty
(the default): no recorder. The value is a name, whatever it looks like
(``record:=123`` is the folder ``123``); an existing path or a blank name is refused at
once; ``autostart`` (``true``, the default): the pursuer activates itself; ``false``:
it waits, inactive, for a lifecycle manager (``ros2 lifecycle set /pursuer activate``).

With a recorder the lockstep plant starts only once the recorder has subscribed
every topic it records (``wait_for_recorder``), so the bag holds every message
from the first step. The launch ends by itself when the plant has simulated its
``duration``: the other nodes then get SIGINT and exit 0, the recorder finishing
its bag. Any other node that exits, or a plant that fails, ends the launch too, with
one line naming it and its exit code, and a non-zero exit code (before: the lockstep
plant waited for ever). Runs on a native Jazzy install (launch and launch_ros are not
on PyPI); without one, ``trio`` runs the same nodes in one process.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, \
    RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, NotEqualsSubstitution, PathJoinSubstitution

from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

BOOL = ['true', 'false']


class LaunchRefused(RuntimeError):
    """A launch argument without meaning, or a node that ended the run (one line)."""


def _check_arguments(context, *args, **kwargs):
    """Refuse a params file that is no file and a record name that cannot be a new bag."""
    params = LaunchConfiguration('params_file').perform(context)
    if not os.path.isfile(params):
        raise LaunchRefused(f'params_file:={params}: no such file (give a params file with '
                            'the pursuer, target_sim and plant sections)')
    record = LaunchConfiguration('record').perform(context)
    if record and not record.strip():
        raise LaunchRefused(f'record:={record!r}: a blank name; give a new bag directory, or '
                            'leave record out')
    if record and (os.path.lexists(record)):
        raise LaunchRefused(f'record:={record}: exists already; choose a new bag directory')
    if record and not os.access(os.path.dirname(os.path.abspath(record)), os.W_OK):
        raise LaunchRefused(f'record:={record}: its folder is not writable')
    return []


def _ended(name):
    """Return the handler for node ``name`` exiting: the plant's 0 ends the run, else a failure."""
    def handler(event, context):
        if context.is_shutdown:
            return []            # the run is ending already: its nodes exit as they should
        if name == 'plant' and event.returncode == 0:
            return [EmitEvent(event=Shutdown(reason='the plant finished the run'))]
        raise LaunchRefused(f'{name} exited with code {event.returncode}: the run ends '
                            '(its own lines above say why)')
    return handler


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments, check them, the nodes (four with the recorder) and the end."""
    params = LaunchConfiguration('params_file')
    record = LaunchConfiguration('record')
    recording = NotEqualsSubstitution(record, '')    # 'true' / 'false', as text
    sim_time = {'use_sim_time': True}
    nodes = {
        'pursuer': Node(package='rangeguide_ros', executable='pursuer', name='pursuer',
                        output='screen', parameters=[params, sim_time, {
                            'autostart': ParameterValue(LaunchConfiguration('autostart'),
                                                        value_type=bool)}],
                        remappings=[('odom', 'pursuer/wheel_odom')]),   # its wheel odometry
        'target_sim': Node(package='rangeguide_ros', executable='target_sim', name='target_sim',
                           output='screen', parameters=[params, sim_time]),
        'plant': Node(package='rangeguide_ros', executable='plant', name='plant',
                      output='screen', parameters=[params, sim_time, {
                          'wait_for_recorder': ParameterValue(recording, value_type=bool)}]),
        # the name as text, whatever it looks like (record:=123 is no integer)
        'recorder': Node(package='rangeguide_ros', executable='recorder', name='recorder',
                         output='screen', condition=IfCondition(recording),
                         parameters=[params, sim_time,
                                     {'path': ParameterValue(record, value_type=str)}]),
    }
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='params file with all three sections',
            default_value=PathJoinSubstitution([FindPackageShare('rangeguide_ros'), 'config',
                                                'paper_maneuver.yaml'])),
        DeclareLaunchArgument('record', default_value='',
                              description='new bag directory to record to (empty: none)'),
        DeclareLaunchArgument('autostart', default_value='true', choices=BOOL,
                              description='the pursuer activates itself (false: it waits for '
                              'a lifecycle manager)'),
        OpaqueFunction(function=_check_arguments),
        *nodes.values(),
        # the plant exits when it has simulated `duration`: the run, and the launch, end;
        # any node that exits otherwise ends it too, naming itself
        *(RegisterEventHandler(OnProcessExit(target_action=node, on_exit=_ended(name)))
          for name, node in nodes.items()),
    ])
