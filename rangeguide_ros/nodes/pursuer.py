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
``pursuer``: range-only guidance node.

Subscribes ``range`` (``sensor_msgs/Range``) and nothing else that reveals a
position of the target; with ``ego_motion: odometry`` also ``odom`` (the
robot's *own* odometry). Publishes ``cmd_vel`` (``Twist``, or ``TwistStamped``
with ``cmd_vel_stamped``), what it believed (``guidance/state``:
``Vector3Stamped`` x = d_hat [m], y = d'_hat [m/s], z = sigma [m/s];
``guidance/command``; ``guidance/target_estimate`` up to 10 Hz where the
estimator has an idea of the target's side), ``/diagnostics``, and every event
it consumed on ``guidance/events`` (``std_msgs/String`` in the recorded form of
:mod:`~rangeguide_ros.core.guidance.events`; transient local, the last
:data:`EVENTS_HISTORY` messages kept for a recorder that subscribes late), so that
``regress`` replays a recording through the same machine, stops included.

Every decision (the readings a command answers, a backlog from its newest, the
control rate, the safety rules and watchdog, clock jumps, run-time changes,
health) is :class:`~rangeguide_ros.core.guidance.machine.PursuerMachine`'s:
this node turns messages, timers, clock jumps and parameter changes into its
events and its actions into messages. Timers: the watchdog on the **steady**
clock every :data:`~rangeguide_ros.core.guidance.step.WATCHDOG_PERIOD`,
diagnostics once a second (steady), control ticks on the node clock. On exit
a zero command.

A **managed** (lifecycle) node: with ``autostart`` (the default) it configures and
activates itself; with ``autostart:=false`` it waits, inactive and sending nothing,
for ``configure`` and ``activate`` (a lifecycle manager, ``ros2 lifecycle set``).
``deactivate`` sends one stop; the machine takes nothing else until activated again.
"""

from __future__ import annotations

from typing import Any

from nav_msgs.msg import Odometry as OdometryMsg
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Range

from .guidance_outputs import EVENTS_HISTORY, GuidanceOutputs
from .messages import qos_by_name, qos_summary, queued, stamp_to_seconds, yaw_of
from .pursuer_setup import frames_of, refuse_lockstep_rate, refuse_looped_topics
from .ros_params import declare_specs, watch_parameters
from .runtime import fault_text, guard, run_nodes
from ..core.guidance.events import (ClockJump, Command, ControlTick, Event, Exit, Fault, Graph,
                                    IncompatibleQos, Lifecycle, Odometry, Reading, Readings,
                                    Reconfigure, Start, WatchdogTick)
from ..core.guidance.machine import PursuerMachine
from ..core.guidance.step import WATCHDOG_PERIOD
from ..params.param_spec import PURSUER_PARAMS
from ..params.pursuer_config import convergence, PursuerSettings

__all__ = ['EVENTS_HISTORY', 'PursuerNode', 'main']

MAX_BATCH = 1000         # readings answered at once at most (a bound on one callback's work)
START_UP_ONLY = ('cmd_vel_stamped', 'range_qos', 'ego_motion', 'autostart')  # shape the node
OK = TransitionCallbackReturn.SUCCESS


class PursuerNode(LifecycleNode):
    """Range in, turn-rate command out: :class:`PursuerMachine` on ROS topics (managed)."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the machine, create the topics."""
        super().__init__('pursuer', **kwargs)
        self._params = declare_specs(self, PURSUER_PARAMS, read_only=START_UP_ONLY)
        self.settings = PursuerSettings.from_params(self._params)
        self._pending: PursuerSettings | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._frames = frames_of(self, self.settings)
        refuse_looped_topics(self, self.settings)
        refuse_lockstep_rate(self, self.settings)
        io = self.settings.io
        self.outputs = GuidanceOutputs(self, io.cmd_vel_stamped, lambda: self.machine.controller
                                       .estimator.relative_position())
        start = Start(*self._now(), params=self._params)
        self.machine = PursuerMachine(self.settings, start, check=convergence,
                                      expected_frame=self._frames['expected_frame_id'],
                                      odometry_topic=self.resolve_topic_name('odom'))
        self._run(start)
        self._range_sub = self.create_subscription(
            Range, 'range', self._guard('range', self._on_range), qos_by_name(io.range_qos),
            qos_overriding_options=QoSOverridingOptions.with_default_policies(),
            event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=self._on_incompatible_qos))
        if io.uses_odometry:
            self.create_subscription(OdometryMsg, 'odom', self._guard('odometry', self._on_odom),
                                     qos_by_name('sensor_data'))
        self._control_timer: Any = None
        self._set_control_rate(self.settings.control_rate)
        self.create_timer(1.0, self._guard('diagnostics', self._publish_diagnostics),
                          clock=self._steady)
        self.create_timer(WATCHDOG_PERIOD, self._guard('watchdog', self._watchdog),
                          clock=self._steady)
        self._jump_handle: Any = None
        self._graph_seen = (1, 1)
        self._watch_jumps()
        watch_parameters(self, PURSUER_PARAMS, self._params, self._validate, self._apply)
        law = self.settings.decisions.law
        self.get_logger().info(
            f'd0={law.d0} m, speed={law.speed} m/s, umax={law.max_turn_rate} rad/s, '
            f'gamma={law.gamma} 1/s, delta={law.delta} m (v*={law.v_star:.3f} m/s), '
            f'estimator={self.settings.decisions.estimator}'
            + ('' if io.autostart else '; inactive until activated (autostart false)'))
        if io.autostart:
            self.trigger_configure()
            self.trigger_activate()

    # -- the lifecycle: the machine decides what each transition means ------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Nothing to build: the settings were checked when they were declared or set."""
        return OK

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Arm the machine (afresh), then the lifecycle's own activation."""
        self._run(Lifecycle('activate', *self._now()))
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """One stop, then nothing until activated."""
        self._run(Lifecycle('deactivate', *self._now()))
        self.outputs.flush()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Back to unconfigured: the machine is inactive already."""
        return OK

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop if active (the machine's deactivation)."""
        self._run(Lifecycle('deactivate', *self._now()))
        self.outputs.flush()
        return OK

    # -- the machine --------------------------------------------------------------------
    def _now(self) -> tuple[float, float]:
        return self.get_clock().now().nanoseconds * 1e-9, self._steady.now().nanoseconds * 1e-9

    def _run(self, event: Event, stamp: Any = None) -> None:
        """Record ``event``, hand it to the machine, carry out its actions."""
        self.outputs.event(event)
        for action in self.machine.handle(event):
            if isinstance(action, Command):
                self.outputs.command(action, self.get_clock().now().to_msg() if stamp is None
                                     else stamp, self._frames['frame_id'],
                                     self.settings.io.cmd_vel_stamp == 'now')
            else:
                self.outputs.log(action)

    def _guard(self, name: str, callback: Any) -> Any:
        return guard(name, callback, self._fault)

    def _fault(self, name: str, err: Exception) -> None:
        """Let the machine stop the robot after a callback raised (else a bare stop)."""
        ros, steady = self._now()
        try:
            self._run(Fault(name, type(err).__name__, fault_text(err), ros, steady),
                      self.get_clock().now().to_msg())
        except Exception:  # noqa: B902 - the stop is best effort from here
            self.outputs.bare_stop()
            raise

    # -- parameters ---------------------------------------------------------------------
    def _validate(self, proposed: dict[str, Any]) -> None:
        """Build the settings the proposal means (once); refuse it if it has none."""
        self._pending = PursuerSettings.from_params(proposed)

    def _apply(self, values: dict[str, Any]) -> None:
        pending, self._pending = self._pending, None
        if pending is None:   # pragma: no cover - rclpy validates before it applies
            return
        old = self.settings
        changed = {k: v for k, v in values.items() if self._params.get(k) != v}
        self._params, self.settings = values, pending
        self._frames = frames_of(self, pending)
        self.machine.expected_frame = self._frames['expected_frame_id']
        self._run(Reconfigure(changed, *self._now(), settings=pending))
        if self.machine.jump_threshold != self._jump_at:
            self._watch_jumps()
        if pending.control_rate != old.control_rate:
            self._set_control_rate(pending.control_rate)

    def _watch_jumps(self) -> None:
        """(Re)register the clock-jump callback with the machine's threshold."""
        if self._jump_handle is not None:
            self._jump_handle.unregister()
        self._jump_at = self.machine.jump_threshold
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=self._jump_at),
                          min_backward=Duration(nanoseconds=-1), on_clock_change=True),
            post_callback=self._guard('clock jump', self._on_clock_jump))

    def _set_control_rate(self, rate: float) -> None:
        if self._control_timer is not None:
            self.destroy_timer(self._control_timer)
            self._control_timer = None
        if rate > 0.0:
            self._control_timer = self.create_timer(
                1.0 / rate, self._guard('control tick', self._on_control_tick))

    # -- inputs -------------------------------------------------------------------------
    def _on_clock_jump(self, jump: TimeJump) -> None:
        self._run(ClockJump(*self._now(), jump.delta.nanoseconds * 1e-9))

    def _on_incompatible_qos(self, event: QoSRequestedIncompatibleQoSInfo) -> None:
        sub = self._range_sub
        offered = '; '.join(qos_summary(info.qos_profile) for info in
                            self.get_publishers_info_by_topic(sub.topic_name)) or 'unknown'
        self._run(IncompatibleQos(sub.topic_name, event.last_policy_kind.name, offered,
                                  qos_summary(sub.qos_profile), *self._now()))

    def _on_range(self, msg: Range) -> None:
        sim_time = self.get_clock().ros_time_is_active
        batch = [msg] if sim_time else self._with_waiting(msg)
        self._run(Readings(tuple(self._reading(m) for m in batch), sim_time),
                  batch[-1].header.stamp)

    def _with_waiting(self, msg: Range) -> list[Range]:
        """Return ``msg`` and every reading queued behind it, oldest first (real time)."""
        return [msg, *queued(self._range_sub, Range, MAX_BATCH - 1)]

    def _reading(self, msg: Range) -> Reading:
        return Reading(stamp_to_seconds(msg.header.stamp), msg.range, msg.min_range,
                       msg.max_range, msg.variance, msg.header.frame_id, *self._now())

    def _on_odom(self, msg: OdometryMsg) -> None:
        """Pass the robot's own odometry (speed and turn rate) to the machine."""
        q = msg.pose.pose.orientation
        p, tw = msg.pose.pose.position, msg.twist.twist
        self._run(Odometry(stamp_to_seconds(msg.header.stamp), p.x, p.y,
                           yaw_of(q.x, q.y, q.z, q.w), tw.linear.x, tw.angular.z,
                           *self._now()))

    def _watchdog(self) -> None:
        """Steady-clock safety check (the machine asks for a count of range publishers)."""
        now = self.get_clock().now()
        count = None
        if self.machine.graph_due:
            count = self.count_publishers(self._range_sub.topic_name)
            self._report_graph()
        self._run(WatchdogTick(now.nanoseconds * 1e-9, self._steady.now().nanoseconds * 1e-9,
                               self.get_clock().ros_time_is_active, count), now.to_msg())
        self.outputs.flush()

    def _report_graph(self) -> None:
        """Tell the machine when the publishers on cmd_vel or the nodes of this name change."""
        me = (self.get_name(), self.get_namespace())
        seen = (self.count_publishers(self.outputs.cmd_vel.topic_name),
                sum(n == me for n in self.get_node_names_and_namespaces()))
        if seen != self._graph_seen:
            self._graph_seen = seen
            self._run(Graph(*seen, *self._now()))

    def _on_control_tick(self) -> None:
        now = self.get_clock().now()
        self._run(ControlTick(now.nanoseconds * 1e-9, self._steady.now().nanoseconds * 1e-9),
                  now.to_msg())

    # -- outputs ------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        health = self.machine.health(self._steady.now().nanoseconds * 1e-9,
                                     odometry=self.settings.io.uses_odometry)
        # named as diagnostic_updater names its tasks with use_fqn, so two robots differ
        self.outputs.health(f'{self.get_fully_qualified_name()}: guidance', health)

    def on_exit(self) -> None:
        """Publish a zero command so the robot stops when the node ends; give it 0.3 s to land."""
        self._run(Exit(*self._now()), self.get_clock().now().to_msg())
        self.outputs.flush()
        # the process ends next: wait (briefly) until reliable subscribers have the stop,
        # or a busy machine can end the process before the last command is on its way
        self.outputs.cmd_vel.wait_for_all_acked(Duration(seconds=0.3))


def main(args: list[str] | None = None) -> int:
    """Run the pursuer node."""
    return run_nodes([PursuerNode], args)
