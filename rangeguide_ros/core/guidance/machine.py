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
The pursuer as one machine: events in, actions out, health on demand.

:class:`PursuerMachine` is every decision of the ``pursuer`` node. The node turns
messages, timers, clock jumps and parameter changes into the events of
:mod:`~rangeguide_ros.core.guidance.events`, gives each to :meth:`PursuerMachine.handle`
and turns the actions it returns into messages and log lines; the offline
simulator and ``regress`` feed the same machine the same events, so a recorded
run replays to the same commands, stops included. Around the rules of
:class:`~rangeguide_ros.core.guidance.step.PursuerStep` (stamps, gate, estimator,
law, safety) it decides:

* **the backlog**: of one callback's readings every one is judged and folded into
  the estimate in order, and one command answers them from the newest (the others
  count as ``stale_dropped``);
* **the control rate**: with ``control_rate`` > 0 a reading commands nothing, the
  control ticks command from the prediction (the watchdog still stops);
* **the graph cadence**: the publishers on the range topic are counted every
  :data:`GRAPH_EVERY` watchdog checks (:attr:`PursuerMachine.graph_due`);
* **which ROS clock jumps count** (:func:`counts_as_clock_jump`, also what the
  node registers with rclpy);
* **reconfiguration**: new settings from the next event on, the noise taken from
  ``Range.variance`` kept across a change;
* **an overdue watchdog**: when the range has been silent beyond ``range_timeout``
  and no watchdog check came for :data:`OVERDUE` seconds (an executor busy with
  parameter sets or an odometry flood), any other event runs the check first, so the
  stop cannot be starved while anything reaches the machine;
* **the paper's conditions**: checked at start, when d(0) is known and on a
  change, warned once per distinct set of failures (ever, not per change);
* **log lines**: at most one per cause every
  :data:`~rangeguide_ros.core.guidance.log_limit.WINDOW` seconds, then its count
  (:class:`~rangeguide_ros.core.guidance.log_limit.LogLimiter`);
* **the lifecycle**: made active unless its start parameters say ``autostart: false``;
  inactive it takes no event but :class:`Lifecycle` (and changes of parameters) and
  sends nothing; ``deactivate`` sends one stop, ``activate`` starts afresh (a new
  estimate, the silence counted from then);
* **health**: :meth:`PursuerMachine.health`, the verdict ``/diagnostics`` shows.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable, get_args, Protocol, Sequence

from .controller import ControlOutput, GuidanceController
from .events import (Action, ClockJump, Command, ControlTick, Event, Exit, Fault, Graph,
                     IncompatibleQos, Level, Lifecycle, Log, Odometry, Readings, Reconfigure,
                     Start, WatchdogTick)
from .log_limit import LogLimiter
from .safety import SafetyMonitor
from .step import PursuerStep, StepConfig, StepRules, WATCHDOG_PERIOD

__all__ = ['ConvergenceCheck', 'GRAPH_CONFIRM', 'GRAPH_EVERY', 'Health', 'MachineSettings',
           'OVERDUE', 'PursuerMachine', 'counts_as_clock_jump']

GRAPH_EVERY = 5     # watchdog checks per count of the range publishers (4 a second)
# [s] a second pursuer must stay this long to be reported (a node that just ended can
# linger in discovery for a moment)
GRAPH_CONFIRM = 2.0
OVERDUE = 2.0 * WATCHDOG_PERIOD   # [s] without a watchdog check: the next event runs one
EVENT_TYPES = get_args(Event)     # every kind of event the machine takes


class MachineSettings(Protocol):
    """What the machine needs of a settings tree (the package's ``PursuerSettings`` is one)."""

    @property
    def decisions(self) -> StepConfig:
        """Return law, estimator, gate and noise."""

    @property
    def rules(self) -> StepRules:
        """Return the rules around them."""

    def with_noise_std(self, std: float) -> MachineSettings:
        """Return these settings assuming range noise ``std`` [m]."""


class ConditionLike(Protocol):
    """One of the paper's conditions, as the machine reports it."""

    @property
    def name(self) -> str:
        """Return its name."""

    @property
    def margin(self) -> float:
        """Return how far it holds (> 0) or fails."""

    @property
    def holds(self) -> bool:
        """Tell whether it holds."""


class ReportLike(Protocol):
    """The paper's verdict on some settings."""

    @property
    def theorem(self) -> str:
        """Return which result applies."""

    @property
    def holds(self) -> bool:
        """Tell whether every condition holds."""

    @property
    def summary(self) -> str:
        """Return one line on the verdict."""

    @property
    def conditions(self) -> Sequence[ConditionLike]:
        """Return each condition."""


# the paper's conditions of some settings and initial distance (analysis.theory's check)
ConvergenceCheck = Callable[[Any, 'float | None'], ReportLike]


def counts_as_clock_jump(delta: float, timeout: float) -> bool:
    """Tell whether a ROS clock step of ``delta`` [s] restarts the estimator (back, > timeout)."""
    return delta < 0.0 or delta > timeout


@dataclass(frozen=True)
class Health:
    """What ``/diagnostics`` shows: a level, one line, and the values behind them."""

    level: Level
    message: str
    values: dict[str, str]


class PursuerMachine:
    """
    Every decision of the pursuer (see the module docstring).

    :param settings: the settings tree (decisions and rules).
    :param start: when the machine was made.
    :param check: the paper's conditions of settings and d(0) (None: not checked).
    :param expected_frame: readings in another frame are counted and warned of ('' none).
    :param odometry_topic: where the odometry comes from (for the log).
    """

    def __init__(self, settings: MachineSettings, start: Start, *,
                 check: ConvergenceCheck | None = None, expected_frame: str = '',
                 odometry_topic: str = 'odom') -> None:
        """Make the machine at ``start``; its first actions come with the first event."""
        self.settings = settings
        self.start = start
        self.active = bool(start.params.get('autostart', True))
        self.step = PursuerStep(settings.decisions, settings.rules, start.steady_now)
        self.expected_frame = expected_frame
        self.odometry_topic = odometry_topic
        self._check = check
        self.theory: ReportLike | None = None
        self._warned: set[tuple] = set()
        self.logs = LogLimiter()
        self._checked_at = start.steady_now       # the last watchdog check or readings [s]
        self._sim_time = False
        self.overdue_checks = 0
        self.stale_dropped = 0
        self.frame_mismatches = 0
        self.incompatible_qos = 0
        self.graph: Graph | None = None     # the last report of the graph (None: all alone)
        self._graph_confirmed = False       # its problem has lasted GRAPH_CONFIRM
        self.odometry_received = 0
        self.faults: Counter[str] = Counter()
        self._ticks = 0
        self._out: list[Action] = []
        self._run_checker()

    # -- state the node shows -----------------------------------------------------------
    @property
    def controller(self) -> GuidanceController:
        """Return the estimator, law and gate and their counters."""
        return self.step.controller

    @property
    def safety(self) -> SafetyMonitor:
        """Return the safety rules' state."""
        return self.step.safety

    @property
    def timed_out(self) -> bool:
        """Tell whether the safe behaviour is on."""
        return self.step.timed_out

    @property
    def rules(self) -> StepRules:
        """Return the rules in force."""
        return self.step.rules

    @property
    def graph_due(self) -> bool:
        """Tell whether the next watchdog check should carry a count of range publishers."""
        return (self._ticks + 1) % GRAPH_EVERY == 0

    @property
    def jump_threshold(self) -> float:
        """Return the forward ROS clock jump [s] beyond which the estimator restarts."""
        return self.step.rules.safety.timeout

    # -- events -------------------------------------------------------------------------
    def handle(self, event: Event) -> list[Action]:
        """Take one event; return the actions it means (and any queued before), in order."""
        now = _steady_of(event, self._checked_at)
        if not isinstance(event, EVENT_TYPES):
            raise TypeError(f'not a pursuer event: {event!r}')
        if isinstance(event, Lifecycle):
            self._lifecycle(event)
        elif not self.active:
            if isinstance(event, Reconfigure):   # the settings an activation starts with
                self._reconfigure(event)       # inactive: nothing else is taken
        else:
            if not isinstance(event, (Readings, WatchdogTick, Start)):
                self._overdue(event, now)
            self._take(event)
        out, self._out = self._out, []
        return self._limited(out, now)

    def _take(self, event: Event) -> None:
        """Decide on one event of an active machine (its actions go to ``_out``)."""
        if isinstance(event, Readings):
            self._readings(event)
        elif isinstance(event, WatchdogTick):
            self._watchdog(event)
        elif isinstance(event, Odometry):
            self._odometry(event)
        elif isinstance(event, ControlTick):
            tick = (self.step.control_tick(event.ros_now) if self.step.rules.control_rate > 0.0
                    else None)          # a tick of a rate no longer set commands nothing
            if tick is not None:
                self._out.append(Command(tick, event.ros_now, 'tick'))
        elif isinstance(event, ClockJump):
            self._clock_jump(event)
        elif isinstance(event, Reconfigure):
            self._reconfigure(event)
        elif isinstance(event, Fault):
            self._fault(event)
        elif isinstance(event, IncompatibleQos):
            self._incompatible(event)
        elif isinstance(event, Graph):
            self._graph(event)
        elif isinstance(event, Exit):
            self._out.append(Command(self._stop(), event.ros_now, 'exit'))

    def _limited(self, actions: list[Action], now: float) -> list[Action]:
        """Pass the commands, and the log lines the limiter lets through (counts first)."""
        kept: list[Action] = [Log(Level(level), text) for level, text in self.logs.due(now)]
        for a in actions:
            if not isinstance(a, Log) or self.logs.admit(a.level, a.text, now):
                kept.append(a)
        return kept

    def _overdue(self, event: Event, now: float) -> None:
        """Run the watchdog check a starved timer did not (see the module docstring)."""
        step = self.step
        if (step.timed_out or now - self._checked_at < OVERDUE
                or not step.silent_beyond_timeout(now)):
            return
        self.overdue_checks += 1
        self._watchdog(WatchdogTick(getattr(event, 'ros_now'), now, self._sim_time, None))

    def _logs(self) -> None:
        self._out += [Log(level, text) for level, text in self.step.take_events()]

    def _readings(self, event: Readings) -> None:
        step, out = self.step, None
        if event.readings:
            self._checked_at = event.readings[-1].steady_now
        for r in event.readings:
            if self.expected_frame and r.frame_id != self.expected_frame:
                self.frame_mismatches += 1
                if self.frame_mismatches == 1:
                    self._out.append(Log(Level.WARN, (
                        f'range frame_id {r.frame_id!r} is not the expected '
                        f'{self.expected_frame!r}; using it anyway (warned once, counted in '
                        'diagnostics)')))
            first = step.first_range is None
            out = step.reading(r.stamp, r.value, min_range=r.min_range, max_range=r.max_range,
                               variance=r.variance, ros_now=r.ros_now, steady_now=r.steady_now,
                               sim_time=event.sim_time)
            self._logs()
            if first and step.first_range is not None:
                self._run_checker()          # d(0) is known: condition (6)
        if out is None:
            return
        self.stale_dropped += len(event.readings) - 1
        if step.rules.control_rate == 0.0:
            self._out.append(Command(out, event.readings[-1].stamp, 'reading'))

    def _watchdog(self, event: WatchdogTick) -> None:
        self._ticks += 1
        self._checked_at, self._sim_time = event.steady_now, event.sim_time
        self._confirm_graph(event.steady_now)
        out = self.step.watchdog(ros_now=event.ros_now, steady_now=event.steady_now,
                                 sim_time=event.sim_time, publishers=event.publishers)
        self._logs()
        if out is not None:
            self._out.append(Command(out, event.ros_now, 'watchdog'))

    def _odometry(self, event: Odometry) -> None:
        self.odometry_received += 1
        if self.odometry_received == 1:
            self._out.append(Log(Level.INFO, f'first odometry on {self.odometry_topic}: the '
                                             'estimator takes its own turn rate from it'))
        self.step.odometry(event.stamp, event.x, event.y, event.yaw, event.v, event.w)
        self._logs()

    def _clock_jump(self, event: ClockJump) -> None:
        self.step.clock_jump(ros_now=event.ros_now, steady_now=event.steady_now)
        self._out.append(Log(Level.WARN, (
            f'ROS clock jumped by {event.delta:+.3f} s: estimator restarted, stamps '
            f're-anchored ({self.safety.clock_jumps} jumps so far)')))

    def _reconfigure(self, event: Reconfigure) -> None:
        settings = event.settings
        if settings is None:
            raise ValueError('Reconfigure without the settings it means')
        noise = self.step.variance_std
        if settings.rules.noise_from_variance and noise is not None:
            settings = settings.with_noise_std(noise)   # the driver's noise stays in force
        self.settings = settings
        self.step.configure(settings.decisions, settings.rules)
        self._run_checker()
        self._out.append(Log(Level.INFO, 'parameters updated'))

    def _fault(self, event: Fault) -> None:
        key = f'{event.callback}: {event.kind}'
        self.faults[key] += 1
        if self.faults[key] == 1:
            self._out.append(Log(Level.ERROR, (
                f'internal fault in the {event.callback} callback ({event.kind}: {event.text}): '
                'safe behaviour until a reading is accepted; counted in diagnostics '
                '(logged once)')))
        self.step.fault(f'internal fault in the {event.callback} callback: {event.kind}')
        self.step.take_events()          # said above, once
        self._out.append(Command(self.step.safe_output(), event.ros_now, 'fault'))

    def _incompatible(self, event: IncompatibleQos) -> None:
        self.incompatible_qos += 1
        if self.incompatible_qos == 1:
            self._out.append(Log(Level.ERROR, (
                f'a publisher on {event.topic} offers QoS incompatible with this subscription '
                f'(policy {event.policy}): it offers [{event.offered}], the pursuer requests '
                f'[{event.requested}]; nothing from it arrives. Fix: range_qos:=sensor_data '
                '(best effort accepts every publisher) or '
                'qos_overrides./range.subscription.reliability:=best_effort')))

    def _lifecycle(self, event: Lifecycle) -> None:
        if event.transition == 'activate' and not self.active:
            s = self.settings
            self.step = PursuerStep(s.decisions, s.rules, event.steady_now)   # afresh
            self._checked_at = event.steady_now
            self.active = True
            self._out.append(Log(Level.INFO, 'activated: following the range'))
        elif event.transition == 'deactivate' and self.active:
            self.active = False
            self._out.append(Command(self._stop('deactivate'), event.ros_now, 'deactivate'))
            self._out.append(Log(Level.INFO, 'deactivated: one stop sent, nothing more until '
                                             'activated'))
        elif event.transition not in ('activate', 'deactivate'):
            raise ValueError(f'not a lifecycle transition: {event.transition!r}')

    def _graph(self, event: Graph) -> None:
        self.graph, self._graph_confirmed = event, False
        self._confirm_graph(event.steady_now)

    def _confirm_graph(self, steady_now: float) -> None:
        """Report a problem of the graph once it has lasted :data:`GRAPH_CONFIRM`."""
        g = self.graph
        if (g is None or self._graph_confirmed or steady_now - g.steady_now < GRAPH_CONFIRM
                or not self._graph_text(g)):
            return
        self._graph_confirmed = True
        self._out.append(Log(Level.ERROR, f'{self._graph_text(g)}: their commands interleave '
                                          'on one base; end the other one (the pursuer keeps '
                                          'running, reported in diagnostics)'))

    @property
    def graph_problem(self) -> str:
        """Return what is wrong with the graph around the pursuer ('' nothing), once confirmed."""
        return self._graph_text(self.graph) if self._graph_confirmed else ''

    @staticmethod
    def _graph_text(g: Graph | None) -> str:
        if g is None:
            return ''
        parts = ([f'{g.same_name} nodes named as this pursuer'] if g.same_name > 1 else []) + (
            [f'{g.cmd_vel_publishers} publishers on its cmd_vel']
            if g.cmd_vel_publishers > 1 else [])
        return ' and '.join(parts)

    def _stop(self, reason: str = 'exit') -> ControlOutput:
        last = self.controller.last
        return last._replace(accepted=False, reason=reason, speed=0.0, turn_rate=0.0)

    # -- the paper's conditions ---------------------------------------------------------
    def _run_checker(self) -> None:
        """Check the conditions; warn once per distinct set of failures."""
        if self._check is None:
            return
        self.theory = report = self._check(self.settings, self.step.first_range)
        failed = tuple((c.name, round(c.margin, 6)) for c in report.conditions if not c.holds)
        if failed and failed not in self._warned:
            self._warned.add(failed)
            self._out.append(Log(Level.WARN, (
                'convergence not guaranteed (the node keeps running; the conditions are '
                'sufficient, not necessary): ' + ', '.join(
                    f'{c.name} margin {c.margin:.3g}' for c in report.conditions
                    if not c.holds) + '. ' + report.summary)))

    # -- health -------------------------------------------------------------------------
    def health(self, steady_now: float, *, odometry: bool = False) -> Health:
        """
        Return the verdict ``/diagnostics`` shows now.

        :param odometry: the pursuer reads its own odometry (``ego_motion: odometry``).
        """
        step, c, theory = self.step, self.controller, self.theory
        rules = step.rules
        problems: list[tuple[Level, str]] = []
        if not self.active:
            return Health(Level.INFO, 'inactive (lifecycle): sends no command until activated',
                          self._values(odometry, c.estimator.noise_std))
        if step.timed_out:
            level, message = Level.ERROR, f'{step.unsafe_reason}: {rules.timeout_action}'
        else:
            # the paper's verdict is shown, not a level: its conditions are sufficient, not
            # necessary, and a setting that fails them fails for ever (robot.yaml's (5)), so
            # a monitor could not tell "fine" from "degraded"; WARN/ERROR are for changes
            level = Level.INFO if c.accepted else Level.WARN
            message = ('tracking' if c.accepted else 'no accepted range yet') + (
                '' if theory is None or theory.holds else
                "; the paper's conditions fail (sufficient, not necessary: see the margins)")
        if self.faults:
            problems.append((Level.ERROR, 'internal faults: ' + ', '.join(
                f'{k} x{v}' for k, v in sorted(self.faults.items()))))
        if self.incompatible_qos:
            problems.append((Level.ERROR, 'a range publisher offers incompatible QoS'))
        if self.graph_problem:
            problems.append((Level.ERROR, self.graph_problem))
        if odometry and c.accepted and not step.odometry_accepted:
            problems.append((Level.WARN, 'no odometry on odom: dead-reckoning the commands'
                             if not self.odometry_received else
                             'every odometry sample refused: dead-reckoning the commands'))
        age = step.odometry_age() if odometry else None
        if age is not None and age > rules.safety.timeout:
            problems.append((Level.WARN, f'odometry {age:.2f} s behind the range: '
                                         'dead-reckoning the commands'))
        est = c.estimator
        told, used = est.told_noise_std, est.noise_std
        if told is not None and used is not None and used > told:
            problems.append((Level.WARN, f'range noise told {told:.3g} m, the readings show '
                                         f'{used:.3g} m: using {used:.3g} m (set '
                                         'range_noise_std)'))
        close = self.safety.separation(steady_now)
        if close:
            problems.append((Level.WARN, close))
        if step.odometry_refused:
            problems.append((Level.WARN, 'odometry refused (' + ', '.join(
                f'{k} {v}' for k, v in sorted(step.odometry_refused.items())) + ')'))
        for worse, text in problems:
            level = max(level, worse)
            message += '; ' + text
        return Health(Level(level), message, self._values(odometry, used))

    def _values(self, odometry: bool, used: float | None) -> dict[str, str]:
        step, c, safety, theory = self.step, self.controller, self.safety, self.theory
        values: dict[str, Any] = {
            'received': step.received, 'stale_dropped': self.stale_dropped,
            'accepted': c.accepted, 'timeouts': step.timeouts,
            'frame_id_mismatches': self.frame_mismatches, 'future_stamps': step.future_stamps,
            'outlier_recoveries': c.recoveries, 'clock_jumps': safety.clock_jumps,
            'stamp_steps': step.clock_steps, 'range_publishers': safety.publishers,
            'incompatible_qos_events': self.incompatible_qos,
            'cmd_vel_publishers': 1 if self.graph is None else self.graph.cmd_vel_publishers,
            **{f'rejected_{k}': v for k, v in sorted(c.rejected.items())},
            'turn_rate': c.last.turn_rate, 'd_hat': c.last.d_hat}
        if odometry:
            values['odometry_received'] = self.odometry_received
            values['odometry_accepted'] = step.odometry_accepted
            values['odometry_fallbacks'] = step.odometry_fallbacks
            values.update({f'rejected_{k}': v for k, v in sorted(step.odometry_refused.items())})
        values['overdue_checks'] = self.overdue_checks
        values['log_lines_held'] = self.logs.suppressed
        values['min_separation'] = step.rules.min_separation
        values['too_close_readings'] = safety.too_close_count
        if used is not None:
            values['noise_std_used'] = f'{used:.4g}'
        values.update({f'estimator_{k}': v for k, v in c.estimator.counters().items()})
        if theory is not None:
            values['conditions'] = theory.theorem + (' hold' if theory.holds else ' fail')
            values.update({f'margin {cond.name}': f'{cond.margin:.4g}'
                           for cond in theory.conditions})
        return {k: str(v) for k, v in values.items()}


def _steady_of(event: Event, otherwise: float) -> float:
    """Return the steady time [s] of an event (its newest reading's; else ``otherwise``)."""
    if isinstance(event, Readings):
        return event.readings[-1].steady_now if event.readings else otherwise
    return float(getattr(event, 'steady_now'))


def replay_events(machine: PursuerMachine, events: Sequence[Event]) -> list[Action]:
    """Feed ``events`` in order; return every action (the simulator's and regress's driver)."""
    actions: list[Action] = []
    for event in events:
        actions += machine.handle(event)
    return actions


def commands_of(actions: Sequence[Action]) -> list[Command]:
    """Return the commands among ``actions``, in order."""
    return [a for a in actions if isinstance(a, Command)]
