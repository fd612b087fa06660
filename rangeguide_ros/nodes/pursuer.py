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

Safety (:mod:`rangeguide_ros.core.safety`): a watchdog on the **steady** clock
publishes ``timeout_action`` whenever the estimate may not drive the robot —
no reading accepted for ``range_timeout`` (silence, every reading refused, no
``/clock``), more publishers on ``range`` than ``range_publishers``, or a
stream inconsistent with one target — and ``/diagnostics`` (also on the steady
clock) reports ERROR with the reason. ROS clock jumps restart the estimator and
re-anchor the stamp rules. On exit it publishes a zero command.
"""

from __future__ import annotations

import math
from typing import Any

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
from ..core.controller import ControlOutput, GuidanceController
from ..core.safety import SafetyConfig, SafetyMonitor
from ..core.theory import check, Report
from ..param_spec import PURSUER_PARAMS
from ..pursuer_config import PursuerConfig

__all__ = ['PursuerNode', 'main']

WATCHDOG_PERIOD = 0.05   # [s] of steady time between safety checks
SAFE_REPEAT = 2          # the safe command goes out every SAFE_REPEAT checks (10 Hz)
SUSPECT = ('stale_stamp', 'outlier')   # refusals that a second source or a spoofer causes
MAX_BATCH = 1000         # readings answered at once at most (a bound on one callback's work)
START_UP_ONLY = ('cmd_vel_stamped', 'range_qos', 'ego_motion')   # they shape the topics


class PursuerNode(Node):
    """Range in, turn-rate command out: :class:`GuidanceController` on ROS topics."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the controller, create the topics."""
        super().__init__('pursuer', **kwargs)
        self._params = declare_specs(self, PURSUER_PARAMS, read_only=START_UP_ONLY)
        self._frames = self._resolve_frames(self._params)
        self.config = PursuerConfig.from_params(self._params)
        self._pending: PursuerConfig | None = None
        self._estimator_settings = dict(self.config.estimator_settings)
        self._variance_std: float | None = None   # noise taken from Range.variance
        self._controller = GuidanceController(self.config.law, self.config.make_estimator(),
                                              self.config.gate)
        self.received = 0
        self.stale_dropped = 0     # readings a newer one answered (judged, not answered)
        self.timeouts = 0
        self.frame_mismatches = 0
        self.future_stamps = 0
        self.incompatible_qos = 0
        self._timed_out = False
        self._unsafe = ''
        self._stale = False
        self._ticks = 0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._safety = SafetyMonitor(self._safety_config(self._params), self._steady_now())
        stamped = self._params['cmd_vel_stamped']
        self._cmd_pub = self.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', 10)
        self._state_pub = self.create_publisher(Vector3Stamped, 'guidance/state', 10)
        self._command_pub = self.create_publisher(TwistStamped, 'guidance/command', 10)
        self._belief_pub = self.create_publisher(PointStamped, 'guidance/target_estimate', 10)
        self._last_belief = -math.inf
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 1)
        self._range_sub = self.create_subscription(
            Range, 'range', self._on_range, qos_by_name(self._params['range_qos']),
            qos_overriding_options=QoSOverridingOptions.with_default_policies(),
            event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=self._on_incompatible_qos))
        self.odometry_received = 0
        self._odom_topic = ''
        if self._params['ego_motion'] == 'odometry':
            sub = self.create_subscription(Odometry, 'odom', self._on_odom,
                                           qos_by_name('sensor_data'))
            self._odom_topic = sub.topic_name
        self._control_timer = None
        self._set_control_rate(self._params['control_rate'])
        self.create_timer(1.0, self._publish_diagnostics, clock=self._steady)
        self.create_timer(WATCHDOG_PERIOD, self._watchdog, clock=self._steady)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=self._params['range_timeout']),
                          min_backward=Duration(nanoseconds=-1), on_clock_change=True),
            post_callback=self._on_clock_jump)
        self._d_init: float | None = None
        self._theory: Report | None = None
        self._warned: tuple = ()
        self._run_checker()
        watch_parameters(self, PURSUER_PARAMS, self._params, self._validate, self._apply)
        law = self._controller.law
        self.get_logger().info(
            f'd0={law.d0} m, speed={law.speed} m/s, umax={law.max_turn_rate} rad/s, '
            f'gamma={law.gamma} 1/s, delta={law.delta} m (v*={law.v_star:.3f} m/s), '
            f'estimator={self._params["estimator"]}')

    # -- public state ----------------------------------------------------------------
    @property
    def controller(self) -> GuidanceController:
        """Return the decision logic (estimator, law, gate) and its counters."""
        return self._controller

    @property
    def theory(self) -> Report | None:
        """Return the paper's conditions for the current parameters (and d(0) once known)."""
        return self._theory

    @property
    def timed_out(self) -> bool:
        """Tell whether the safe behaviour is on (the estimate may not drive the robot)."""
        return self._timed_out

    @property
    def safety(self) -> SafetyMonitor:
        """Return the safety rules' state (clock jumps, publishers seen)."""
        return self._safety

    @property
    def unsafe_reason(self) -> str:
        """Return why the safe behaviour is on ('' while tracking)."""
        return self._unsafe

    # -- the paper's conditions ---------------------------------------------------------
    def _run_checker(self) -> None:
        """Check Theorem 3.1 / Corollary 3.1; warn once per distinct set of failures."""
        self._theory = check(self.config.bounds(self._d_init))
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
    @staticmethod
    def _safety_config(p: dict[str, Any]) -> SafetyConfig:
        return SafetyConfig(timeout=p['range_timeout'], max_publishers=p['range_publishers'])

    def _validate(self, proposed: dict[str, Any]) -> None:
        """Build the configuration the proposal means (once); refuse it if it has none."""
        noise = self._variance_std if proposed['range_noise_from_variance'] else None
        self._pending = PursuerConfig.from_params(proposed, noise_std=noise)
        self._safety_config(proposed)

    def _apply(self, values: dict[str, Any]) -> None:
        old, new = self._params, self._pending
        if new is None:   # pragma: no cover - rclpy validates before it applies
            return
        self._params, self.config, self._pending = values, new, None
        self._frames = self._resolve_frames(values)
        self._use_config(new, restart=values['estimator'] != old['estimator'])
        self._safety.config = self._safety_config(values)
        if values['control_rate'] != old['control_rate']:
            self._set_control_rate(values['control_rate'])
        self._run_checker()
        self.get_logger().info('parameters updated')

    def _resolve_frames(self, p: dict[str, Any]) -> dict[str, str]:
        return {k: frame(self.get_namespace(), p[k]) for k in ('frame_id', 'expected_frame_id')}

    def _use_config(self, config: PursuerConfig, *, restart: bool = False) -> None:
        """Hand a new configuration to the controller; a changed estimator starts afresh."""
        c = self._controller
        c.set_law(config.law)
        c.gate = config.gate
        old = {k: v for k, v in self._estimator_settings.items() if k != 'measurement_std'}
        new = {k: v for k, v in config.estimator_settings.items() if k != 'measurement_std'}
        if restart or old != new:
            c.set_estimator(config.make_estimator())
        else:            # at most the noise changed: keep the estimate
            c.estimator.set_noise_std(config.noise_std)
        self._estimator_settings = dict(config.estimator_settings)

    def _noise_from(self, msg: Range) -> None:
        """With range_noise_from_variance, follow the driver's Range.variance when it is set."""
        var = msg.variance
        if not (self._params['range_noise_from_variance'] and math.isfinite(var) and var > 0.0):
            return
        std = math.sqrt(var)
        if std != self.config.noise_std and std >= 1e-6:
            self._variance_std = std
            self.config = self.config.with_noise_std(std)
            self._use_config(self.config)

    def _set_control_rate(self, rate: float) -> None:
        if self._control_timer is not None:
            self.destroy_timer(self._control_timer)
            self._control_timer = None
        if rate > 0.0:
            self._control_timer = self.create_timer(1.0 / rate, self._on_control_tick)

    # -- clocks -------------------------------------------------------------------------
    def _steady_now(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    def _sim_time(self) -> bool:
        """Tell whether the node clock runs on /clock (use_sim_time, also set at run time)."""
        return self.get_clock().ros_time_is_active

    def _on_clock_jump(self, jump: TimeJump) -> None:
        """Forget the estimate and re-anchor the rules: the ROS clock jumped or changed source."""
        now = self.get_clock().now().nanoseconds * 1e-9
        self._controller.restart()
        self._safety.jump(ros_now=now, steady_now=self._steady_now())
        self.get_logger().warning(
            f'ROS clock jumped by {jump.delta.nanoseconds * 1e-9:+.3f} s '
            f'({jump.clock_change.name}): estimator restarted, stamps re-anchored '
            f'({self._safety.clock_jumps} jumps so far)')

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
        """Judge one reading and fold it into the estimate; return the command it means."""
        self.received += 1
        now_s = self.get_clock().now().nanoseconds * 1e-9
        steady = self._steady_now()
        stamp = stamp_to_seconds(msg.header.stamp)
        expected = self._frames['expected_frame_id']
        if expected and msg.header.frame_id != expected:
            self.frame_mismatches += 1
            if self.frame_mismatches == 1:
                self.get_logger().warning(
                    f'range frame_id {msg.header.frame_id!r} is not the expected {expected!r}; '
                    'using it anyway (warned once, counted in diagnostics)')
        self._noise_from(msg)
        c = self._controller
        first = c.accepted == 0
        accepted_before = c.accepted
        future = stamp > now_s + self._params['max_future']
        if future:
            self.future_stamps += 1      # refused: the command is held
            out = c.last
        else:
            out = c.on_range(stamp, msg.range, min_range=msg.min_range,
                             max_range=msg.max_range, now=now_s)
        accepted = c.accepted > accepted_before
        suspect = not accepted and (future or out.reason in SUSPECT)
        self._safety.set_clock(sim_time=self._sim_time(), ros_now=now_s, steady_now=steady)
        self._safety.reading(accepted=accepted, steady_now=steady, ros_now=now_s,
                             suspect=suspect)
        self._judge(steady, now_s)
        if self._timed_out:
            out = self._safe_output()
        if first and accepted:
            self._d_init = float(msg.range)     # d(0) for condition (6)
            self._run_checker()
        return out

    def _on_odom(self, msg: Odometry) -> None:
        """Pass the robot's own odometry (speed and turn rate) to the estimator."""
        self.odometry_received += 1
        if self.odometry_received == 1:
            self.get_logger().info(f'first odometry on {self._odom_topic}: the estimator '
                                   'takes its own turn rate from it')
        q = msg.pose.pose.orientation
        yaw = yaw_of(q.x, q.y, q.z, q.w)
        p, tw = msg.pose.pose.position, msg.twist.twist
        self._controller.on_odometry(stamp_to_seconds(msg.header.stamp), p.x, p.y, yaw,
                                     tw.linear.x, tw.angular.z)

    def _refusals(self) -> str:
        c = self._controller
        counts = dict(c.rejected)
        if self.future_stamps:
            counts['future_stamp'] = self.future_stamps
        return ', '.join(f'{k} {v}' for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))

    def _judge(self, steady: float, ros_now: float) -> None:
        """Apply the safety verdict: enter or leave the safe behaviour."""
        reason, stale = self._safety.verdict(steady_now=steady, ros_now=ros_now,
                                             refused=self._refusals)
        if reason and stale and (not self._timed_out or not self._stale):
            # a silence: the estimate is out of date; the readings that clear the verdict
            # build a fresh one (no stale derivative survives)
            self._controller.restart()
        self._stale = bool(reason) and stale
        if reason and not self._timed_out:
            self._timed_out = True
            self.timeouts += 1
            self.get_logger().error(f'{reason}: {self._params["timeout_action"]} until it clears')
        elif not reason and self._timed_out:
            self._timed_out = False
            self.get_logger().info('range is back: tracking resumed')
        self._unsafe = reason

    def _safe_output(self) -> ControlOutput:
        law = self._controller.law
        circle = self._params['timeout_action'] == 'circle'
        nan = float('nan')
        return ControlOutput(False, 'timeout', nan, nan, nan, law.speed if circle else 0.0,
                             law.max_turn_rate if circle else 0.0)

    def _watchdog(self) -> None:
        """Steady-clock safety check; while unsafe, publish the safe behaviour at 10 Hz."""
        steady = self._steady_now()
        now = self.get_clock().now()
        self._ticks += 1
        if self._ticks % 5 == 0:          # the graph, 4 times a second
            self._safety.publishers = self.count_publishers(self._range_sub.topic_name)
        self._safety.set_clock(sim_time=self._sim_time(), ros_now=now.nanoseconds * 1e-9,
                               steady_now=steady)
        was = self._timed_out
        self._judge(steady, now.nanoseconds * 1e-9)
        if self._timed_out and (not was or self._ticks % SAFE_REPEAT == 0):
            self._publish(self._safe_output(), now.to_msg())

    def _on_control_tick(self) -> None:
        if self._timed_out:
            return          # the watchdog commands while the estimate may not drive
        now = self.get_clock().now()
        out = self._controller.on_tick(now.nanoseconds * 1e-9)
        self._publish(out, now.to_msg())

    def _publish(self, out: ControlOutput, stamp: Any) -> None:
        # The command goes out first and as cheaply as possible; the beliefs follow.
        twist = Twist()
        twist.linear.x = out.speed
        twist.angular.z = out.turn_rate
        stamped = self._params['cmd_vel_stamped']
        if not stamped:
            self._cmd_pub.publish(twist)
        command, state = listened(self._command_pub), listened(self._state_pub)
        if not (stamped or command or state or listened(self._belief_pub)):
            return      # nobody reads the beliefs: build nothing more
        cmd = TwistStamped(twist=twist)
        cmd.header.stamp = stamp
        cmd.header.frame_id = self._frames['frame_id']
        if stamped:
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
        rel = self._controller.estimator.relative_position()
        if rel is None:
            return
        self._last_belief = t
        point = PointStamped(header=header)
        point.point.x, point.point.y = rel
        self._belief_pub.publish(point)

    def _publish_diagnostics(self) -> None:
        c = self._controller
        # named as diagnostic_updater names its tasks: "<node name>: <task>"
        status = DiagnosticStatus(name=f'{self.get_name()}: guidance', hardware_id='none')
        theory = self._theory
        ok = c.accepted and theory is not None and theory.holds and not self._timed_out
        if self._timed_out:
            status.level = DiagnosticStatus.ERROR
            status.message = f'{self._unsafe}: {self._params["timeout_action"]}'
        else:
            status.level = DiagnosticStatus.OK if ok else DiagnosticStatus.WARN
            status.message = ('tracking' if c.accepted else 'no accepted range yet') + (
                '' if theory is None or theory.holds else '; convergence not guaranteed')
        if self.incompatible_qos:
            status.level = DiagnosticStatus.ERROR
            status.message += '; a range publisher offers incompatible QoS'
        if self._params['ego_motion'] == 'odometry' and c.accepted and not self.odometry_received:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += '; no odometry on odom: dead-reckoning the commands'
        values = {'received': self.received, 'stale_dropped': self.stale_dropped,
                  'accepted': c.accepted,
                  'timeouts': self.timeouts, 'frame_id_mismatches': self.frame_mismatches,
                  'future_stamps': self.future_stamps, 'outlier_recoveries': c.recoveries,
                  'clock_jumps': self._safety.clock_jumps,
                  'range_publishers': self._safety.publishers,
                  'incompatible_qos_events': self.incompatible_qos,
                  **{f'rejected_{k}': v for k, v in sorted(c.rejected.items())},
                  'turn_rate': c.last.turn_rate, 'd_hat': c.last.d_hat}
        if self._params['ego_motion'] == 'odometry':
            values['odometry_received'] = self.odometry_received
        est = c.estimator
        for name in ('rejected', 'rescues'):    # the estimator's own robust counters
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
        self._cmd_pub.publish(stop if self._params['cmd_vel_stamped'] else stop.twist)
        # the process ends next: wait (briefly) until reliable subscribers have the stop,
        # or a busy machine can end the process before the last command is on its way
        self._cmd_pub.wait_for_all_acked(Duration(seconds=0.3))


def main(args: list[str] | None = None) -> int:
    """Run the pursuer node."""
    return run_nodes([PursuerNode], args)
