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
``target_sim``: publishes the target's ground truth and its own odometry.

Ground truth goes on ``target/odom`` (in ``world_frame``), the target's own
odometry on ``target/wheel_odom`` (in ``odom_frame``: its start pose is the
origin).

The motion comes from a core target model chosen by ``model`` and its
settings; bounds, seed and initial pose are parameters. It listens to
``pursuer/odom`` only because the ``evasive`` model steers away from the
pursuer (the pursuer itself never sees either odometry).

Real time: a timer at ``publish_rate`` on the node clock. Simulated time
(``use_sim_time`` and ``lockstep``): each ``pursuer/odom`` stamped t from the
plant advances the target (and the node's clock) to t and answers on
``lockstep/target_next`` with the state it will have at the next step (the
command is held over a step), preceded by the state at t itself whenever t
is not the step it foresaw (the first step, an irregular interval). That
topic is the plant's only view of the target in lockstep; ``target/odom``
goes to observers (monitor, recorder) and is not built when none listens.
It does not subscribe to ``/clock``.
"""

from __future__ import annotations

import sys
from typing import Any

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.node import Node

from .messages import frame, listened, odometry
from .ros_params import declare_specs
from .runtime import LockstepClock, run_nodes
from .wire import planar_odometry
from ..core.kinematics import relative_to, step, UnicycleState
from ..core.stamps import to_seconds
from ..params.param_spec import TARGET_SIM_PARAMS
from ..params.params_file import beside_params_file, params_files_in
from ..params.scenario import target_limits_from_params, target_model_from_params
from ..params.scenario import target_start_from_params

__all__ = ['AHEAD_TOPIC', 'TargetSimNode', 'main']

AHEAD_TOPIC = 'lockstep/target_next'   # lockstep only: the target's state one step ahead


class TargetSimNode(Node):
    """A simulated target driven by a core motion model."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the model, create the topics."""
        super().__init__('target_sim', **kwargs)
        p = declare_specs(self, TARGET_SIM_PARAMS, read_only=True)  # start-up only
        # a relative command table is relative to the params file that names it
        p['scripted.path'] = beside_params_file(p['scripted.path'], params_files_in(sys.argv))
        self._p = p
        self._limits = target_limits_from_params(p)
        self._model = target_model_from_params(p)
        self._state = target_start_from_params(p)
        self._origin = self._state
        ns = self.get_namespace()
        names = ('world_frame', 'odom_frame', 'base_frame', 'truth_frame')
        self.frames = {k: frame(ns, p[k]) for k in names}
        self._cmd = (0.0, 0.0)
        self._time: float | None = None
        self._pursuer = UnicycleState(0.0, 0.0, 0.0)
        self._pub = self.create_publisher(Odometry, 'target/odom', 10)
        self._wheel_pub = self.create_publisher(Odometry, 'target/wheel_odom', 10)
        self.create_subscription(Odometry, 'pursuer/odom', self._on_pursuer, 10, raw=True)
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and p['lockstep']
        self._step_clock = LockstepClock(self) if self.lockstep else None
        self._last_ns: int | None = None      # stamp of the last lockstep step [ns]
        self._foreseen: tuple[int, int] | None = None   # stamp of the last state sent ahead
        if self.lockstep:
            self._ahead_pub = self.create_publisher(Odometry, AHEAD_TOPIC, 10)
        else:
            self.create_timer(1.0 / p['publish_rate'], self._on_timer)
        self.get_logger().info(f'model {p["model"]}, vmax {p["max_speed"]} m/s, '
                               f'umax {p["max_turn_rate"]} rad/s')

    def _advance_to(self, t: float, stamp: Any) -> None:
        if self._time is not None and t > self._time:
            self._state = step(self._state, *self._cmd, t - self._time, self._limits)
        if self._time is None or t >= self._time:
            self._time = t
            self._cmd = self._model.command(t, self._state, self._pursuer)
        applied = max(-self._limits.max_turn_rate, min(self._limits.max_turn_rate, self._cmd[1]))
        f = self.frames
        # lockstep: the plant waits for the state at this step if it was not sent ahead
        unforeseen = self.lockstep and (stamp.sec, stamp.nanosec) != self._foreseen
        observed = listened(self._pub)
        if unforeseen or observed:
            msg = odometry(self._state, applied, stamp, f['world_frame'], f['truth_frame'])
            if unforeseen:
                self._ahead_pub.publish(msg)
            if observed:
                self._pub.publish(msg)
        if listened(self._wheel_pub):
            own = relative_to(self._state, self._origin)
            self._wheel_pub.publish(odometry(own, applied, stamp, f['odom_frame'],
                                             f['base_frame']))

    def _on_pursuer(self, raw: bytes) -> None:
        odom = planar_odometry(raw)
        self._pursuer = odom.state
        if self._step_clock is not None:
            self._step_clock.step_to(*odom.stamp)
            self._advance_to(to_seconds(*odom.stamp), Time(sec=odom.stamp[0],
                                                           nanosec=odom.stamp[1]))
            self._look_ahead(odom.stamp[0] * 10 ** 9 + odom.stamp[1])

    def _look_ahead(self, ns: int) -> None:
        """
        Publish on ``lockstep/target_next`` the state the target will have at the next step.

        The command is held over a step, so the next state is known now; the
        plant measures the next range with it at once instead of waiting a
        round trip (the lockstep's speed across processes). The next step is
        taken to come as long after this one as this one after the last (exact
        for sensor rates that divide 1 s in whole nanoseconds; where it is not,
        the state at the step itself follows when the step comes, and the
        plant waits for it).
        """
        last, self._last_ns = self._last_ns, ns
        if last is None or not ns > last:
            return
        sec, nanosec = divmod(2 * ns - last, 10 ** 9)
        self._foreseen = (sec, nanosec)
        t_next = to_seconds(sec, nanosec)
        state = step(self._state, *self._cmd, t_next - self._time, self._limits)
        self._ahead_pub.publish(odometry(state, self._cmd[1], Time(sec=sec, nanosec=nanosec),
                                         self.frames['world_frame'], self.frames['truth_frame']))

    def _on_timer(self) -> None:
        now = self.get_clock().now()
        self._advance_to(now.nanoseconds * 1e-9, now.to_msg())


def main(args: list[str] | None = None) -> int:
    """Run the target simulator."""
    return run_nodes([TargetSimNode], args)
