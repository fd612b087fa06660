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
``plant``: the pursuer's kinematics and range sensor, standing in for hardware.

Integrates the unicycle from ``cmd_vel`` (saturated to ``max_speed`` and
``max_turn_rate``, last command held; ``actuator.*`` add first-order lag and
rate bounds, :mod:`rangeguide_ros.core.world.robot`), computes the true range to the
latest ``target/odom`` and publishes ``range`` through the core sensor model,
plus ground truth on ``pursuer/odom`` (in ``world_frame``), the pursuer's own
odometry on ``pursuer/wheel_odom`` (in ``odom_frame``, REP 105: its start pose
is the origin; ``odometry.*`` add scale error, gyro bias and noise), the true
range and range rate on ``truth`` (``Vector3Stamped``: x = d [m], y = d'
[m/s], z = d - ``markers.d0`` [m]), both robots' true poses every step on
``pursuer/pose`` and ``target/pose`` (``PoseStamped`` in ``world_frame``: what a 3D
view draws at the step rate) and, every ``markers.period``, ``markers``
(``visualization_msgs/MarkerArray`` in ``world_frame``: the d0 circle around
the true target and both robots). Frame ids are namespace-aware
(:func:`~rangeguide_ros.nodes.messages.frame`).

Real time (``use_sim_time`` false): a timer at ``sensor.rate`` on the node clock.

Simulated time (``use_sim_time`` true and ``lockstep`` true): the plant is the
clock master. Step k at t_k = k / sensor.rate: publish ``/clock`` = t_k; take
the target's state at t_k from ``lockstep/target_next`` (target_sim sends it a
step ahead, else wait for it); publish the range reading (t_k), then
``pursuer/odom`` (t_k), and unless the sensor dropped the reading wait for the
pursuer's command; integrate to t_(k+1). It sets its own clock to t_k rather than hear
its ``/clock`` back. Nothing is timed by the wall clock, so a run is
the same however loaded the machine is. A missing peer stops the clock: the
plant warns every 2 s what it is waiting for.
"""

from __future__ import annotations

from enum import Enum
import math
import sys
from typing import Any

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Range
from visualization_msgs.msg import Marker, MarkerArray

from .messages import (frame, listened, odometry, pose_stamped, qos_by_name, seconds_to_stamp,
                       stamp_to_seconds)
from .recorder import READY_TOPIC
from .ros_params import declare_specs
from .runtime import LockstepClock, run_nodes
from .target_sim import AHEAD_TOPIC
from .wire import planar_odometry
from ..core.kinematics import range_and_rate, UnicycleLimits, UnicycleState
from ..core.world.robot import OdometrySample, PursuerPlant
from ..core.world.sensor import RangeChannel
from ..params.param_spec import PLANT_PARAMS
from ..params.params_file import beside_params_file, params_files_in
from ..params.scenario import (actuator_from_params, faults_from_params, odometry_from_params,
                               PlantShell, sensor_from_params)

__all__ = ['Phase', 'PlantNode', 'main']

_STEADY = ClockType.STEADY_TIME


class Phase(Enum):
    """Where a lockstep step is: what the plant waits for before it goes on."""

    STARTING = 'peers (pursuer on range, target_sim on pursuer/odom, the recorder if awaited)'
    TARGET = "the target's state (lockstep/target_next from target_sim)"
    COMMAND = 'cmd_vel'
    FINISHED = 'nothing (finished)'


class PlantNode(Node):
    """Kinematic plant and range sensor; clock master in simulated time."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, create topics, start stepping."""
        super().__init__('plant', **kwargs)
        p = declare_specs(self, PLANT_PARAMS, read_only=True)  # start-up only
        # a relative error trace is relative to the params file that names it
        p['sensor.trace'] = beside_params_file(p['sensor.trace'], params_files_in(sys.argv))
        self._p = shell = PlantShell.from_params(p)
        self._limits = UnicycleLimits(shell.max_speed, shell.max_turn_rate)
        self._sensor_cfg = sensor_from_params(p)
        self._channel = RangeChannel(self._sensor_cfg, faults_from_params(p), seed=shell.seed)
        self._ends: tuple[float, float, float, float] | None = None   # at the last sample
        self._pending = 0
        self._state = UnicycleState(shell.initial_x, shell.initial_y, shell.initial_theta, 0.0)
        self._body = PursuerPlant(self._state, self._limits, actuator_from_params(p),
                                  odometry_from_params(p), seed=shell.seed)
        self._wheel: list[OdometrySample] = []   # odometry samples not yet published
        self._wheel_started = False
        ns = self.get_namespace()
        self.frames = {k: frame(ns, p[k])
                       for k in ('world_frame', 'odom_frame', 'base_frame', 'truth_frame',
                                 'sensor_frame_id')}
        self._last_markers = -math.inf
        self._cmd = (0.0, 0.0)
        self._target: UnicycleState | None = None
        self._held: dict[tuple[int, int], UnicycleState] = {}   # lockstep: target by stamp
        self.finished = False
        self.started_at = math.nan      # steady time of the first lockstep step [s]
        self._range_pub = self.create_publisher(Range, 'range', qos_by_name(shell.range_qos))
        self._odom_pub = self.create_publisher(Odometry, 'pursuer/odom', 10)
        self._wheel_pub = self.create_publisher(Odometry, 'pursuer/wheel_odom', 10)
        self._truth_pub = self.create_publisher(Vector3Stamped, 'truth', 10)
        self._marker_pub = self.create_publisher(MarkerArray, 'markers', 10)
        self._pose_pubs = (self.create_publisher(PoseStamped, 'pursuer/pose', 10),
                           self.create_publisher(PoseStamped, 'target/pose', 10))
        stamped = shell.cmd_vel_stamped
        self.create_subscription(TwistStamped if stamped else Twist, 'cmd_vel', self._on_cmd, 10)
        self._dt = 1.0 / shell.sensor_rate
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and shell.lockstep
        # lockstep: target_sim's states by stamp, the next step's sent a step ahead (one
        # delivery a step); real time: the latest ground truth
        self._target_topic = AHEAD_TOPIC if self.lockstep else 'target/odom'
        self.create_subscription(Odometry, self._target_topic, self._on_target, 10, raw=True)
        faults = self._channel.faults
        # lockstep: the world runs clock_jump_by [s] from clock_jump_at with nothing sent
        stall = faults.clock_stall
        self._jump_at = None if stall is None else stall[0]
        if self._jump_at is not None and not self.lockstep:
            self.get_logger().warning('faults.clock_jump_by: a simulated-time fault (lockstep, '
                                      'use_sim_time); the real-time clock does not jump')
            self._jump_at = None
        if self.lockstep:
            self._step_clock = LockstepClock(self)     # it publishes /clock: it need not hear it
            self._clock_pub = self.create_publisher(ClockMsg, '/clock', 10)
            self._phase = Phase.STARTING
            self._ready_polls = 0
            self._k = 0
            steady = Clock(clock_type=_STEADY)
            self._start_timer = self.create_timer(0.05, self._try_start, clock=steady)
            self._watch = (self._phase, -1)
            self.create_timer(2.0, self._warn_if_stalled, clock=steady)
            self._steady = steady
            self._progress_at: tuple[float, int] | None = None
            self.create_timer(5.0, self._log_progress, clock=steady)
        else:
            self._last_time: Time | None = None
            self.create_timer(self._dt, self._on_real_time_tick)
        self.get_logger().info(
            f'{"lockstep simulated" if self.lockstep else "real"} time, sensor '
            f'{p["sensor.rate"]} Hz, noise {p["sensor.noise_std"]} m')

    # -- inputs -------------------------------------------------------------------------
    def _on_cmd(self, msg: Twist | TwistStamped) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        speed, turn = twist.linear.x, twist.angular.z
        if math.isfinite(speed) and math.isfinite(turn):
            self._cmd = (speed, turn)
        if self.lockstep and self._phase is Phase.COMMAND:
            self._pending -= 1
            if self._pending <= 0:
                self._advance()

    def _on_target(self, raw: bytes) -> None:
        odom = planar_odometry(raw)
        if not self.lockstep:
            self._target = odom.state
            return
        # by stamp: the next step's state (sent a step ahead) can pass this step's
        self._held[odom.stamp] = odom.state
        if self._phase is Phase.TARGET and odom.stamp == self._stamp_key():
            self._measure()
            self._wait_or_advance()

    # -- outputs ------------------------------------------------------------------------
    def _publish_odom(self, stamp: Any) -> None:
        self._publish_ground_truth(stamp)
        self._publish_wheel(stamp)

    def _publish_ground_truth(self, stamp: Any) -> None:
        f = self.frames
        self._odom_pub.publish(odometry(self._state, self._applied_turn(), stamp,
                                        f['world_frame'], f['truth_frame']))

    def _publish_wheel(self, stamp: Any) -> None:
        """Publish the pursuer's own (drifting) odometry samples, REP 105, if anyone listens."""
        if not self._wheel_started:    # the start: the odom frame's origin
            self._wheel_started = True
            first = self._body.first_odometry(stamp_to_seconds(stamp))
            self._wheel = [first] if first is not None else []
        wheel, self._wheel = self._wheel, []
        if not listened(self._wheel_pub):
            return
        f = self.frames
        for s in wheel:
            self._wheel_pub.publish(odometry(UnicycleState(s.x, s.y, s.theta, s.v), s.w,
                                             seconds_to_stamp(s.t), f['odom_frame'],
                                             f['base_frame']))

    def _move(self, t: float, dt: float) -> None:
        """Move the pursuer's body by dt [s] from t [s]; keep its odometry samples."""
        self._wheel.extend(self._body.advance(t, dt, self._cmd[0], self._cmd[1]))
        self._state = self._body.state

    def _publish_truth(self, t: float, stamp: Any) -> None:
        """Publish the true d and d', both robots' poses, and (every markers.period) markers."""
        if self._target is None:
            return
        for pub, state in zip(self._pose_pubs, (self._state, self._target)):
            if listened(pub):     # every step: the 3D panel draws the robots at the step rate
                pub.publish(pose_stamped(state, stamp, self.frames['world_frame']))
        period = self._p.markers_period
        if (period > 0.0 and t >= self._last_markers + period - 1e-9
                and listened(self._marker_pub)):
            self._last_markers = t
            self._marker_pub.publish(self._markers(stamp))
        if not listened(self._truth_pub):
            return
        d, d_dot = range_and_rate(self._state, self._target)
        truth = Vector3Stamped()
        truth.header.stamp = stamp
        truth.header.frame_id = self.frames['world_frame']
        truth.vector.x, truth.vector.y = d, d_dot
        truth.vector.z = d - self._p.markers_d0
        self._truth_pub.publish(truth)

    def _markers(self, stamp: Any) -> MarkerArray:
        world, d0, tgt = self.frames['world_frame'], self._p.markers_d0, self._target
        out = MarkerArray()
        spheres = ((0, self._state, (0.1, 0.3, 1.0)), (1, tgt, (1.0, 0.2, 0.1)))
        for ident, state, (r, g, b) in spheres:
            m = Marker(ns='robots', id=ident, type=Marker.SPHERE, action=Marker.ADD)
            m.header.stamp, m.header.frame_id = stamp, world
            m.pose.position.x, m.pose.position.y = state.x, state.y
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = 0.3
            m.color.r, m.color.g, m.color.b, m.color.a = r, g, b, 1.0
            out.markers.append(m)
        if d0 > 0.0:        # the d0 circle: a flat translucent disc of radius d0 (one marker)
            ring = Marker(ns='d0', id=2, type=Marker.CYLINDER, action=Marker.ADD)
            ring.header.stamp, ring.header.frame_id = stamp, world
            ring.pose.position.x, ring.pose.position.y = tgt.x, tgt.y
            ring.pose.orientation.w = 1.0
            ring.scale.x = ring.scale.y = 2.0 * d0
            ring.scale.z = 0.01
            ring.color.g, ring.color.a = 0.8, 0.3
            out.markers.append(ring)
        return out

    def _applied_turn(self) -> float:
        return self._body.turn_rate

    def _publish_range(self, t: float) -> int:
        """Sample the true range at t [s] through the channel; return messages published."""
        if self._target is None:
            return 0
        true_range = math.hypot(self._state.x - self._target.x, self._state.y - self._target.y)
        ends = (self._state.x, self._state.y, self._target.x, self._target.y)
        last = self._ends or ends
        travel = math.hypot(ends[0] - last[0], ends[1] - last[1]) \
            + math.hypot(ends[2] - last[2], ends[3] - last[3])
        self._ends = ends
        c = self._sensor_cfg
        sent = 0
        for measured_at, reading in self._channel.step(t, true_range, travel):
            # Range knows only ULTRASOUND and INFRARED; radio ranging is reported as INFRARED.
            msg = Range(radiation_type=Range.INFRARED,
                        field_of_view=self._p.field_of_view, min_range=c.min_range,
                        max_range=c.max_range, range=reading, variance=c.variance)
            msg.header.stamp = seconds_to_stamp(measured_at)
            msg.header.frame_id = self.frames['sensor_frame_id']
            self._range_pub.publish(msg)
            sent += 1
        return sent

    # -- real time ----------------------------------------------------------------------
    def _on_real_time_tick(self) -> None:
        now = self.get_clock().now()
        if self._last_time is not None:
            dt = (now - self._last_time).nanoseconds * 1e-9
            if dt > 0.0:
                self._move(self._last_time.nanoseconds * 1e-9, dt)
        self._last_time = now
        self._publish_odom(now.to_msg())
        self._publish_range(now.nanoseconds * 1e-9)
        self._publish_truth(now.nanoseconds * 1e-9, now.to_msg())

    # -- lockstep simulated time ---------------------------------------------------------
    def _stamp_key(self) -> tuple[int, int]:
        stamp = seconds_to_stamp(self._k * self._dt)
        return stamp.sec, stamp.nanosec

    def _peers_ready(self) -> bool:
        return (self.count_subscribers('range') >= self._p.min_range_subscribers
                and self.count_publishers('cmd_vel') > 0
                and self.count_publishers(self._target_topic) > 0
                and self.count_subscribers('pursuer/odom') >= self._p.min_odom_subscribers
                and (not self._p.wait_for_recorder or self.count_publishers(READY_TOPIC) > 0))

    def _try_start(self) -> None:
        # Discovery reports endpoints one by one: start once the graph has looked
        # complete for 10 polls in a row (0.5 s), so no first message goes unheard.
        self._ready_polls = self._ready_polls + 1 if self._peers_ready() else 0
        if self._phase is Phase.STARTING and self._ready_polls >= 10:
            self.destroy_timer(self._start_timer)
            self.get_logger().info('peers matched: starting the simulated clock')
            self._progress_at = (self._steady.now().nanoseconds * 1e-9, 0)
            self.started_at = self._progress_at[0]
            self._begin_step()

    def _begin_step(self) -> None:
        if self._jump_at is not None and self._k * self._dt >= self._jump_at - 1e-9:
            self._jump_clock()
        t = self._k * self._dt
        if self._p.duration > 0.0 and t > self._p.duration + 1e-9:
            self._phase = Phase.FINISHED
            self.finished = True
            wall = self._steady.now().nanoseconds * 1e-9 - self.started_at
            total = self._p.duration
            self.get_logger().info(
                f'simulated {total} s in {self._k} steps and {wall:.2f} s of wall time from '
                f'the first step: real-time factor {total / max(wall, 1e-9):.1f}')
            return
        stamp = seconds_to_stamp(t)
        self._step_clock.step_to(stamp.sec, stamp.nanosec)
        self._clock_pub.publish(ClockMsg(clock=stamp))
        self._phase = Phase.TARGET
        if (stamp.sec, stamp.nanosec) in self._held:
            # the target's state came a step ahead: what the pursuer reads (its odometry,
            # the range) goes out first, the ground truth only observers read after it
            self._publish_wheel(stamp)
            self._measure()
            self._publish_ground_truth(stamp)
            self._wait_or_advance()
        else:               # not sent ahead: target_sim answers with this step's state
            self._publish_odom(stamp)

    def _jump_clock(self) -> None:
        """
        Run the world ``faults.clock_jump_by`` with nothing sent: /clock jumps over it.

        Both robots move on (the pursuer on its last command; target_sim, stepped
        by the next odometry's stamp, over the whole interval at once); the range
        channel is not stepped; the robot's odometry samples go out after it.
        """
        self._jump_at = None
        by = self._channel.faults.clock_jump_by
        steps = max(1, round(by / self._dt))
        before = (self._k - 1) * self._dt
        for _ in range(steps):
            self._move(self._k * self._dt, self._dt)
            self._k += 1
        self._held.clear()           # states sent ahead for a step that never came
        self.get_logger().warning(f'faults.clock_jump_by: /clock jumps from {before:.3f} s '
                                  f'to {self._k * self._dt:.3f} s (nothing sent between)')

    def _measure(self) -> None:
        """Publish this step's range reading(s) and the truth; count the answers due."""
        t = self._k * self._dt
        key = self._stamp_key()
        self._target = self._held.pop(key)
        for old in [k for k in self._held if k < key]:
            del self._held[old]
        self._pending = self._publish_range(t)
        self._publish_truth(t, seconds_to_stamp(t))

    def _wait_or_advance(self) -> None:
        # the pursuer answers every range message with one command: wait for all of them
        if self._pending > 0:
            self._phase = Phase.COMMAND
        else:
            self._advance()

    def _advance(self) -> None:
        self._move(self._k * self._dt, self._dt)
        self._k += 1
        self._begin_step()

    def _log_progress(self) -> None:
        """Every 5 s of wall time: simulated time, real-time factor and ETA."""
        if self._phase in (Phase.STARTING, Phase.FINISHED):
            return
        wall = self._steady.now().nanoseconds * 1e-9
        if self._progress_at is None:
            self._progress_at = (wall, self._k)
            return
        wall0, k0 = self._progress_at
        self._progress_at = (wall, self._k)
        rtf = (self._k - k0) * self._dt / max(wall - wall0, 1e-9)
        t, total = self._k * self._dt, self._p.duration
        eta = f', ETA {(total - t) / rtf:.0f} s' if total > 0 and rtf > 0 else ''
        self.get_logger().info(f'simulated {t:.1f} s' + (f' of {total:g} s' if total else '')
                               + f', real-time factor {rtf:.1f}{eta}')

    def _warn_if_stalled(self) -> None:
        now = (self._phase, self._k)
        if now == self._watch and self._phase is not Phase.FINISHED:
            self.get_logger().warning(f'simulated clock held at t={self._k * self._dt:.3f} s: '
                                      f'waiting for {self._phase.value}')
        self._watch = now


def main(args: list[str] | None = None) -> int:
    """Run the plant; in lockstep it exits when ``duration`` is simulated."""
    holder: list[PlantNode] = []

    def make() -> PlantNode:
        holder.append(PlantNode())
        return holder[0]

    return run_nodes([make], args, until=lambda: bool(holder) and holder[0].finished)
