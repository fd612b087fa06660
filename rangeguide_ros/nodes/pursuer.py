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
position of the target; with ``ego_motion: odometry`` also ``odom``
(``nav_msgs/Odometry``: the robot's *own* wheel or visual odometry, whose
speed and turn rate ``kalman_turn`` takes instead of its commands). For every
range message it publishes one command on ``cmd_vel`` (``Twist``, or
``TwistStamped`` with ``cmd_vel_stamped``): an accepted reading updates the
estimate and the law; a rejected one (NaN, +-Inf, out of range or with invalid
limits, stale or future stamp, outlier) holds the last command. Overload (real
time): readings that queued up while it worked are all judged and folded into
the estimate in order, and one command answers them from the newest
(``stale_dropped`` in diagnostics counts the readings left unanswered); in
simulated time every reading is answered. With
``control_rate`` > 0 it instead commands at that rate from the estimator's
prediction. It also publishes what it believed: ``guidance/state``
(``Vector3Stamped``: x = d_hat [m], y = d'_hat [m/s], z = sigma [m/s]),
``guidance/command`` (``TwistStamped``), ``/diagnostics``, and where the
estimator has an idea of the target's side (``kalman_turn``), up to 10 times a
second ``guidance/target_estimate`` (``PointStamped`` in ``frame_id``: a sketch
for display, see the estimator).

Safety (:mod:`rangeguide_ros.core.guidance.safety`): a watchdog on the **steady** clock
publishes ``timeout_action`` whenever the estimate may not drive the robot —
no reading accepted for ``range_timeout`` (silence, every reading refused, no
``/clock``), more publishers on ``range`` than ``range_publishers``, or a
stream inconsistent with one target — and ``/diagnostics`` (also on the steady
clock) reports ERROR with the reason. ROS clock jumps restart the estimator and
re-anchor the stamp rules. On exit it publishes a zero command.
"""

from __future__ import annotations

import math
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Range

from .messages import frame, listened, qos_by_name, qos_summary, stamp_to_seconds, yaw_of
from .ros_params import declare_specs, watch_parameters
from .runtime import run_nodes
from ..core.analysis.theory import check, Report
from ..core.errors import UserError
from ..core.guidance.controller import ControlOutput, GuidanceController
from ..core.guidance.safety import SafetyMonitor
from ..core.guidance.step import PursuerStep, StepRules, WATCHDOG_PERIOD
from ..params.param_spec import PURSUER_PARAMS
from ..params.pursuer_config import PursuerConfig, PursuerShell

__all__ = ['PursuerNode', 'main']

MAX_BATCH = 1000         # readings answered at once at most (a bound on one callback's work)
START_UP_ONLY = ('cmd_vel_stamped', 'range_qos', 'ego_motion')   # they shape the topics
PUBLISHED = ('cmd_vel', 'guidance/state', 'guidance/command', 'guidance/target_estimate',
             '/diagnostics')


class PursuerNode(Node):
    """Range in, turn-rate command out: :class:`GuidanceController` on ROS topics."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the controller, create the topics."""
        super().__init__('pursuer', **kwargs)
        self._params = declare_specs(self, PURSUER_PARAMS, read_only=START_UP_ONLY)
        self._frames = self._resolve_frames(self._params)
        self._shell = PursuerShell.from_params(self._params)
        self.config = PursuerConfig.from_params(self._params)
        self._pending: tuple[PursuerConfig, StepRules] | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._step = PursuerStep(self.config, StepRules.from_params(self._params),
                                 self._steady_now())
        self.stale_dropped = 0     # readings a newer one answered (judged, not answered)
        self.frame_mismatches = 0
        self.incompatible_qos = 0
        self.faults: dict[str, int] = {}    # exceptions caught in callbacks, by callback and kind
        self._ticks = 0
        self._refuse_looped_topics()
        stamped = self._shell.cmd_vel_stamped
        self._cmd_pub = self.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', 10)
        self._state_pub = self.create_publisher(Vector3Stamped, 'guidance/state', 10)
        self._command_pub = self.create_publisher(TwistStamped, 'guidance/command', 10)
        self._belief_pub = self.create_publisher(PointStamped, 'guidance/target_estimate', 10)
        self._last_belief = -math.inf
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 1)
        self._range_sub = self.create_subscription(
            Range, 'range', self._guard('range', self._on_range),
            qos_by_name(self._shell.range_qos),
            qos_overriding_options=QoSOverridingOptions.with_default_policies(),
            event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=self._on_incompatible_qos))
        self.odometry_received = 0
        self._odom_topic = ''
        if self._shell.uses_odometry:
            sub = self.create_subscription(Odometry, 'odom',
                                           self._guard('odometry', self._on_odom),
                                           qos_by_name('sensor_data'))
            self._odom_topic = sub.topic_name
        self._control_timer = None
        self._set_control_rate(self._shell.control_rate)
        self.create_timer(1.0, self._guard('diagnostics', self._publish_diagnostics),
                          clock=self._steady)
        self.create_timer(WATCHDOG_PERIOD, self._guard('watchdog', self._watchdog),
                          clock=self._steady)
        self._jump_handle = None
        self._watch_jumps(self._shell.range_timeout)
        self._theory: Report | None = None
        self._warned: tuple = ()
        self._run_checker()
        watch_parameters(self, PURSUER_PARAMS, self._params, self._validate, self._apply)
        law = self.controller.law
        self.get_logger().info(
            f'd0={law.d0} m, speed={law.speed} m/s, umax={law.max_turn_rate} rad/s, '
            f'gamma={law.gamma} 1/s, delta={law.delta} m (v*={law.v_star:.3f} m/s), '
            f'estimator={self._shell.estimator}')

    # -- public state ----------------------------------------------------------------
    @property
    def step(self) -> PursuerStep:
        """Return the pursuer's decisions (rules, safety, controller) and their counters."""
        return self._step

    @property
    def controller(self) -> GuidanceController:
        """Return the decision logic (estimator, law, gate) and its counters."""
        return self._step.controller

    @property
    def received(self) -> int:
        """Return how many range readings arrived."""
        return self._step.received

    @property
    def timeouts(self) -> int:
        """Return how often the safe behaviour started."""
        return self._step.timeouts

    def _refuse_looped_topics(self) -> None:
        """Refuse remaps that make an input topic one the pursuer publishes (one line)."""
        outputs = {self.resolve_topic_name(t): t for t in PUBLISHED}
        inputs = ['range'] + (['odom'] if self._shell.uses_odometry else [])
        for topic in inputs:
            name = self.resolve_topic_name(topic)
            if name in outputs:
                raise UserError(f'{topic} resolves to {name}, the topic the pursuer publishes '
                                f'{outputs[name]} on: remap {topic} to its own topic')

    @property
    def future_stamps(self) -> int:
        """Return how many readings were refused for stamps in the future."""
        return self._step.future_stamps

    @property
    def theory(self) -> Report | None:
        """Return the paper's conditions for the current parameters (and d(0) once known)."""
        return self._theory

    @property
    def timed_out(self) -> bool:
        """Tell whether the safe behaviour is on (the estimate may not drive the robot)."""
        return self._step.timed_out

    @property
    def safety(self) -> SafetyMonitor:
        """Return the safety rules' state (clock jumps, publishers seen)."""
        return self._step.safety

    @property
    def unsafe_reason(self) -> str:
        """Return why the safe behaviour is on ('' while tracking)."""
        return self._step.unsafe_reason

    # -- fail-safe callbacks ------------------------------------------------------------
    def _guard(self, name: str, callback: Callable[..., None]) -> Callable[..., None]:
        """
        Return ``callback`` made fail-safe: nothing it raises ends the node.

        An exception stops the robot (the safe command, until a reading is accepted
        again), is counted in diagnostics and logged once per callback and kind with
        its value, and the next call runs as usual.
        """
        def call(*args: Any) -> None:
            try:
                callback(*args)
            except Exception as err:  # noqa: B902 - a callback must never end the node
                self._fault(name, err)
        return call

    def _fault(self, name: str, err: Exception) -> None:
        key = f'{name}: {type(err).__name__}'
        self.faults[key] = self.faults.get(key, 0) + 1
        text = str(err).splitlines()[0][:200] if str(err) else ''
        if self.faults[key] == 1:
            self.get_logger().error(f'internal fault in the {name} callback ({type(err).__name__}'
                                    f': {text}): safe behaviour until a reading is accepted; '
                                    'counted in diagnostics (logged once)')
        try:
            self._step.fault(f'internal fault in the {name} callback: {type(err).__name__}')
            self._step.take_events()          # logged above, once
            now = self.get_clock().now()
            self._publish(self._step.safe_output(), now.to_msg())
        except Exception:  # noqa: B902 - the stop is best effort from here
            self._cmd_pub.publish(Twist() if not self._shell.cmd_vel_stamped
                                  else TwistStamped())

    # -- the paper's conditions ---------------------------------------------------------
    def _run_checker(self) -> None:
        """Check Theorem 3.1 / Corollary 3.1; warn once per distinct set of failures."""
        self._theory = check(self.config.bounds(self._step.first_range))
        failed = tuple((c.name, round(c.margin, 6)) for c in self._theory.conditions
                       if not c.holds)
        if failed and failed != self._warned:
            self.get_logger().warning(
                'convergence not guaranteed (the node keeps running; the conditions are '
                'sufficient, not necessary): ' + ', '.join(
                    f'{c.name} margin {c.margin:.3g}' for c in self._theory.conditions
                    if not c.holds) + '. ' + self._theory.summary)
        self._warned = failed

    # -- parameters -------------------------------------------------------------------
    def _validate(self, proposed: dict[str, Any]) -> None:
        """Build the configuration the proposal means (once); refuse it if it has none."""
        from_variance = PursuerShell.from_params(proposed).range_noise_from_variance
        noise = self._step.variance_std if from_variance else None
        self._pending = (PursuerConfig.from_params(proposed, noise_std=noise),
                         StepRules.from_params(proposed))

    def _apply(self, values: dict[str, Any]) -> None:
        try:
            self._apply_checked(values)
        except Exception as err:  # noqa: B902 - a parameter change must never end the node
            self._fault('parameters', err)

    def _apply_checked(self, values: dict[str, Any]) -> None:
        old, pending = self._shell, self._pending
        if pending is None:   # pragma: no cover - rclpy validates before it applies
            return
        self._params, (self.config, rules), self._pending = values, pending, None
        self._shell = shell = PursuerShell.from_params(values)
        self._frames = self._resolve_frames(values)
        self._step.configure(self.config, rules)
        if shell.range_timeout != old.range_timeout:
            self._watch_jumps(shell.range_timeout)
        if shell.control_rate != old.control_rate:
            self._set_control_rate(shell.control_rate)
        self._run_checker()
        self.get_logger().info('parameters updated')

    def _watch_jumps(self, timeout: float) -> None:
        """(Re)register the clock-jump callback: forward jumps beyond ``timeout`` [s] count."""
        clock = self.get_clock()
        if self._jump_handle is not None:
            self._jump_handle.unregister()
        self._jump_threshold = timeout
        self._jump_handle = clock.create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=timeout),
                          min_backward=Duration(nanoseconds=-1), on_clock_change=True),
            post_callback=self._guard('clock jump', self._on_clock_jump))

    @property
    def jump_threshold(self) -> float:
        """Return the forward ROS clock jump [s] that restarts the estimator."""
        return self._jump_threshold

    def _resolve_frames(self, p: dict[str, Any]) -> dict[str, str]:
        return {k: frame(self.get_namespace(), p[k]) for k in ('frame_id', 'expected_frame_id')}

    def _set_control_rate(self, rate: float) -> None:
        if self._control_timer is not None:
            self.destroy_timer(self._control_timer)
            self._control_timer = None
        if rate > 0.0:
            self._control_timer = self.create_timer(
                1.0 / rate, self._guard('control tick', self._on_control_tick))

    # -- clocks -------------------------------------------------------------------------
    def _steady_now(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    def _sim_time(self) -> bool:
        """Tell whether the node clock runs on /clock (use_sim_time, also set at run time)."""
        return self.get_clock().ros_time_is_active

    def _on_clock_jump(self, jump: TimeJump) -> None:
        """Forget the estimate and re-anchor the rules: the ROS clock jumped or changed source."""
        now = self.get_clock().now().nanoseconds * 1e-9
        self._step.clock_jump(ros_now=now, steady_now=self._steady_now())
        self.get_logger().warning(
            f'ROS clock jumped by {jump.delta.nanoseconds * 1e-9:+.3f} s '
            f'({jump.clock_change.name}): estimator restarted, stamps re-anchored '
            f'({self.safety.clock_jumps} jumps so far)')

    def _on_incompatible_qos(self, event: QoSRequestedIncompatibleQoSInfo) -> None:
        self.incompatible_qos += 1
        if self.incompatible_qos > 1:
            return
        offered = '; '.join(qos_summary(info.qos_profile)
                            for info in self.get_publishers_info_by_topic(
                                self._range_sub.topic_name)) or 'unknown'
        self.get_logger().error(
            f'a publisher on {self._range_sub.topic_name} offers QoS incompatible with this '
            f'subscription (policy {event.last_policy_kind.name}): it offers [{offered}], the '
            f'pursuer requests [{qos_summary(self._range_sub.qos_profile)}]; nothing from it '
            'arrives. Fix: range_qos:=sensor_data (best effort accepts every publisher) or '
            'qos_overrides./range.subscription.reliability:=best_effort')

    # -- data path ----------------------------------------------------------------------
    def _on_range(self, msg: Range) -> None:
        batch = [msg] if self._sim_time() else self._with_waiting(msg)
        for reading in batch:
            out = self._take(reading)
        self.stale_dropped += len(batch) - 1
        if self._control_timer is None:
            self._publish(out, batch[-1].header.stamp)

    def _with_waiting(self, msg: Range) -> list[Range]:
        """
        Return ``msg`` and every reading queued behind it, oldest first.

        In real time the pursuer answers a backlog once, from its newest reading:
        each reading is still judged (stamp, gate, spoof and silence rules) and
        folded into the estimate in order, but only the newest gets a command,
        so the reading behind a command is never older than one answer's
        backlog. In simulated time every reading is answered (lockstep waits
        for each), so this is not called there.
        """
        batch = [msg]
        handle = self._range_sub.handle
        while len(batch) < MAX_BATCH:
            with handle:
                taken = handle.take_message(Range, False)
            if taken is None:
                break
            batch.append(taken[0])
        return batch

    def _take(self, msg: Range) -> ControlOutput:
        """Translate one reading into a step call; return the command it means."""
        expected = self._frames['expected_frame_id']
        if expected and msg.header.frame_id != expected:
            self.frame_mismatches += 1
            if self.frame_mismatches == 1:
                self.get_logger().warning(
                    f'range frame_id {msg.header.frame_id!r} is not the expected {expected!r}; '
                    'using it anyway (warned once, counted in diagnostics)')
        step = self._step
        first = step.first_range is None
        out = step.reading(stamp_to_seconds(msg.header.stamp), msg.range,
                           min_range=msg.min_range, max_range=msg.max_range,
                           variance=msg.variance,
                           ros_now=self.get_clock().now().nanoseconds * 1e-9,
                           steady_now=self._steady_now(), sim_time=self._sim_time())
        self._log_events()
        if first and step.first_range is not None:
            self._run_checker()     # d(0) is known: condition (6)
        return out

    def _log_events(self) -> None:
        log = self.get_logger()
        for level, text in self._step.take_events():
            # rclpy refuses one call site logging at several severities: one site each
            if level == 'error':
                log.error(text)
            elif level == 'warning':
                log.warning(text)
            else:
                log.info(text)

    def _on_odom(self, msg: Odometry) -> None:
        """Pass the robot's own odometry (speed and turn rate) to the estimator."""
        self.odometry_received += 1
        if self.odometry_received == 1:
            self.get_logger().info(f'first odometry on {self._odom_topic}: the estimator '
                                   'takes its own turn rate from it')
        q = msg.pose.pose.orientation
        yaw = yaw_of(q.x, q.y, q.z, q.w)
        p, tw = msg.pose.pose.position, msg.twist.twist
        self._step.odometry(stamp_to_seconds(msg.header.stamp), p.x, p.y, yaw,
                            tw.linear.x, tw.angular.z)
        self._log_events()

    def _watchdog(self) -> None:
        """Steady-clock safety check; while unsafe, publish the safe behaviour at 10 Hz."""
        now = self.get_clock().now()
        self._ticks += 1
        publishers = None
        if self._ticks % 5 == 0:          # the graph, 4 times a second
            publishers = self.count_publishers(self._range_sub.topic_name)
        out = self._step.watchdog(ros_now=now.nanoseconds * 1e-9, steady_now=self._steady_now(),
                                  sim_time=self._sim_time(), publishers=publishers)
        self._log_events()
        if out is not None:
            self._publish(out, now.to_msg())

    def _on_control_tick(self) -> None:
        now = self.get_clock().now()
        out = self._step.control_tick(now.nanoseconds * 1e-9)
        if out is not None:
            self._publish(out, now.to_msg())

    def _publish(self, out: ControlOutput, stamp: Any) -> None:
        # The command goes out first and as cheaply as possible; the beliefs follow.
        twist = Twist()
        twist.linear.x = out.speed
        twist.angular.z = out.turn_rate
        stamped = self._shell.cmd_vel_stamped
        if not stamped:
            self._cmd_pub.publish(twist)
        command, state = listened(self._command_pub), listened(self._state_pub)
        if not (stamped or command or state or listened(self._belief_pub)):
            return      # nobody reads the beliefs: build nothing more
        cmd = TwistStamped(twist=twist)
        cmd.header.stamp = stamp
        cmd.header.frame_id = self._frames['frame_id']
        if stamped and self._shell.cmd_vel_stamp == 'now':
            now = TwistStamped(twist=twist)
            now.header.stamp = self.get_clock().now().to_msg()
            now.header.frame_id = cmd.header.frame_id
            self._cmd_pub.publish(now)
        elif stamped:
            self._cmd_pub.publish(cmd)
        if state:
            belief = Vector3Stamped(header=cmd.header)
            belief.vector.x, belief.vector.y = out.d_hat, out.d_dot_hat
            belief.vector.z = out.sigma
            self._state_pub.publish(belief)
        if command:
            self._command_pub.publish(cmd)
        self._publish_belief(cmd.header)

    def _publish_belief(self, header: Any) -> None:
        """Where the estimator believes the target is (ekf only), at most 10 Hz of stamps."""
        t = stamp_to_seconds(header.stamp)
        if not t >= self._last_belief + 0.1 and t >= self._last_belief:
            return
        if not listened(self._belief_pub):
            return
        rel = self.controller.estimator.relative_position()
        if rel is None:
            return
        self._last_belief = t
        point = PointStamped(header=header)
        point.point.x, point.point.y = rel
        self._belief_pub.publish(point)

    def _publish_diagnostics(self) -> None:
        c = self.controller
        # named as diagnostic_updater names its tasks with use_fqn: "<fully qualified node
        # name>: <task>", so two robots' pursuers (/robot1/pursuer, /robot2/pursuer) differ
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: guidance',
                                  hardware_id='none')
        theory = self._theory
        ok = c.accepted and theory is not None and theory.holds and not self.timed_out
        if self.timed_out:
            status.level = DiagnosticStatus.ERROR
            status.message = f'{self.unsafe_reason}: {self._shell.timeout_action}'
        else:
            status.level = DiagnosticStatus.OK if ok else DiagnosticStatus.WARN
            status.message = ('tracking' if c.accepted else 'no accepted range yet') + (
                '' if theory is None or theory.holds else '; convergence not guaranteed')
        if self.faults:
            status.level = DiagnosticStatus.ERROR
            status.message += '; internal faults: ' + ', '.join(
                f'{k} x{v}' for k, v in sorted(self.faults.items()))
        if self.incompatible_qos:
            status.level = DiagnosticStatus.ERROR
            status.message += '; a range publisher offers incompatible QoS'
        step = self._step
        odometry = self._shell.uses_odometry
        if odometry and c.accepted and not step.odometry_accepted:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += ('; no odometry on odom: dead-reckoning the commands'
                               if not self.odometry_received else
                               '; every odometry sample refused: dead-reckoning the commands')
        age = step.odometry_age() if odometry else None
        if age is not None and age > self._shell.range_timeout:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f'; odometry {age:.2f} s behind the range: turn rate held'
        est = c.estimator
        told, used = est.told_noise_std, est.noise_std
        if told is not None and used is not None and used > told:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += (f'; range noise told {told:.3g} m, the readings show '
                               f'{used:.3g} m: using {used:.3g} m (set range_noise_std)')
        close = self.safety.separation(self._steady_now())
        if close:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f'; {close}'
        if step.odometry_refused:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += '; odometry refused (' + ', '.join(
                f'{k} {v}' for k, v in sorted(step.odometry_refused.items())) + ')'
        values = {'received': self.received, 'stale_dropped': self.stale_dropped,
                  'accepted': c.accepted,
                  'timeouts': self.timeouts, 'frame_id_mismatches': self.frame_mismatches,
                  'future_stamps': self.future_stamps, 'outlier_recoveries': c.recoveries,
                  'clock_jumps': self.safety.clock_jumps,
                  'stamp_steps': self._step.clock_steps,
                  'range_publishers': self.safety.publishers,
                  'incompatible_qos_events': self.incompatible_qos,
                  **{f'rejected_{k}': v for k, v in sorted(c.rejected.items())},
                  'turn_rate': c.last.turn_rate, 'd_hat': c.last.d_hat}
        if odometry:
            values['odometry_received'] = self.odometry_received
            values['odometry_accepted'] = step.odometry_accepted
            values.update({f'rejected_{k}': v for k, v in sorted(step.odometry_refused.items())})
        values['min_separation'] = step.rules.min_separation
        values['too_close_readings'] = self.safety.too_close_count
        if used is not None:
            values['noise_std_used'] = f'{used:.4g}'
        for name in ('rejected', 'rescues', 'restarts', 'believed'):   # the estimator's own
            if hasattr(est, name):
                values[f'estimator_{name}'] = getattr(est, name)
        if theory is not None:
            values['conditions'] = theory.theorem + (' hold' if theory.holds else ' fail')
            values.update({f'margin {cond.name}': f'{cond.margin:.4g}'
                           for cond in theory.conditions})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def on_exit(self) -> None:
        """Publish a zero command so the robot stops when the node ends; give it 0.3 s to land."""
        stop = TwistStamped()
        stop.header.stamp = self.get_clock().now().to_msg()
        stop.header.frame_id = self._frames['frame_id']
        self._cmd_pub.publish(stop if self._shell.cmd_vel_stamped else stop.twist)
        # the process ends next: wait (briefly) until reliable subscribers have the stop,
        # or a busy machine can end the process before the last command is on its way
        self._cmd_pub.wait_for_all_acked(Duration(seconds=0.3))


def main(args: list[str] | None = None) -> int:
    """Run the pursuer node."""
    return run_nodes([PursuerNode], args)
