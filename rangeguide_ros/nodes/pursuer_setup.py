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

"""The pursuer node's start-up refusals and its frames (names the graph gives it)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from .guidance_outputs import PUBLISHED
from .messages import frame
from ..core.errors import UserError
from ..params.params_file import lockstep_rate_problem
from ..params.pursuer_config import PursuerSettings

__all__ = ['frames_of', 'refuse_lockstep_rate', 'refuse_looped_topics']


def refuse_looped_topics(node: Node, settings: PursuerSettings) -> None:
    """Refuse remaps that make an input topic one the pursuer publishes (one line)."""
    outputs = {node.resolve_topic_name(t): t for t in PUBLISHED}
    inputs = ['range'] + (['odom'] if settings.io.uses_odometry else [])
    for topic in inputs:
        name = node.resolve_topic_name(topic)
        if name in outputs:
            raise UserError(f'{topic} resolves to {name}, the topic the pursuer publishes '
                            f'{outputs[name]} on: remap {topic} to its own topic')


def refuse_lockstep_rate(node: Node, settings: PursuerSettings) -> None:
    """Refuse a fixed control rate beside a lockstep plant: its clock would never move."""
    problem = lockstep_rate_problem(settings.control_rate,
                                    bool(node.get_parameter('use_sim_time').value), sys.argv)
    if problem:
        raise UserError(problem)


def frames_of(node: Node, settings: PursuerSettings) -> dict[str, str]:
    """Return the command frame and the expected range frame, in the node's namespace."""
    io = settings.io
    return {'frame_id': frame(node.get_namespace(), io.frame_id),
            'expected_frame_id': frame(node.get_namespace(), io.expected_frame_id)}
