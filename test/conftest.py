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

"""Shared fixtures and rigs: paths, DDS domains, installed executables, rclpy test rigs."""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'


@pytest.fixture(scope='session')
def config_dir() -> Path:
    """Return the repository's config/ directory."""
    return CONFIG


# Each test that talks DDS uses domain BASE + offset, offset in [0, DOMAIN_SPAN). Under
# pytest-xdist (make test runs 3 workers) worker N adds N * DOMAIN_SPAN. Two suites on one
# host stay apart when their bases are 3 * DOMAIN_SPAN apart: set RANGEGUIDE_TEST_DOMAIN
# (0-118; docs/testing.md). Unset, the base is drawn from the process id.
DOMAIN_SPAN = 38
WORKERS_MAX = 3           # the xdist workers the domain plan has room for


# The files whose tests take longest (docs/testing.md), run first: xdist hands out the
# work in collection order, so a long file started last would hold the whole suite.
LONGEST_FIRST = ('test_system.py', 'test_matrix.py', 'test_falsify.py', 'test_theory.py',
                 'test_replay_live.py', 'test_regress.py', 'test_failsafe.py', 'test_safety.py')


def pytest_collection_modifyitems(items: list) -> None:
    """Order the collected tests: the longest files first, the rest as collected."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def _worker() -> int:
    """Return this xdist worker's index (0 without xdist)."""
    name = os.environ.get('PYTEST_XDIST_WORKER', '')
    return int(name[2:]) if name.startswith('gw') and name[2:].isdigit() else 0


def domain_base() -> int:
    """Return the first DDS domain of this process (RANGEGUIDE_TEST_DOMAIN, or from the pid)."""
    worker = _worker()
    if worker >= WORKERS_MAX:
        raise pytest.UsageError(f'at most {WORKERS_MAX} xdist workers have DDS domains')
    text = os.environ.get('RANGEGUIDE_TEST_DOMAIN')
    if text is None:        # the controller's pid, shared by its workers
        pid = os.getppid() if 'PYTEST_XDIST_WORKER' in os.environ else os.getpid()
        return (pid % 2) * WORKERS_MAX * DOMAIN_SPAN + worker * DOMAIN_SPAN
    base = int(text)
    top = 232 - WORKERS_MAX * DOMAIN_SPAN
    if not 0 <= base <= top:
        raise pytest.UsageError(f'RANGEGUIDE_TEST_DOMAIN must lie in 0-{top}, got {text}')
    return base + worker * DOMAIN_SPAN


def isolate_dds(offset: int = 0) -> str:
    """Give this test its own DDS domain on localhost (base + offset); return the domain id."""
    if not 0 <= offset < DOMAIN_SPAN:
        raise ValueError(f'domain offset {offset} outside 0-{DOMAIN_SPAN - 1}')
    domain = str(domain_base() + offset)
    os.environ['ROS_DOMAIN_ID'] = domain
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return domain


def package_prefix() -> Path:
    """
    Return the install prefix of rangeguide_ros, found the way ROS finds it.

    ``RANGEGUIDE_INSTALL`` (an install space) when set; else the install space
    ``make`` builds (``.ws/install`` beside this tree) when it exists; else the
    package's prefix on ``AMENT_PREFIX_PATH`` (a sourced workspace, and what
    ``colcon test`` sets up), isolated or merged.
    """
    given = os.environ.get('RANGEGUIDE_INSTALL')
    if given is None and (ROOT / '.ws' / 'install' / 'rangeguide_ros').is_dir():
        given = str(ROOT / '.ws' / 'install')
    if given is not None:
        return Path(given) / 'rangeguide_ros'
    marker = Path('share', 'ament_index', 'resource_index', 'packages', 'rangeguide_ros')
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry and (Path(entry) / marker).is_file():
            return Path(entry)
    raise pytest.UsageError('rangeguide_ros is not installed: run make test, or source the '
                            'workspace (colcon build; source install/setup.bash)')


def mcap_records(data: bytes):
    """Yield (offset, opcode, length) of the top-level records of an MCAP file's bytes."""
    pos = 8
    while pos + 9 <= len(data) - 8:
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], 'little')
        yield pos, opcode, length
        pos += 9 + length


def shortened(name: str, folder: Path, duration: float) -> Path:
    """Write config/``name`` into ``folder`` with runs of ``duration`` s (its plant's 150.0)."""
    text = (CONFIG / name).read_text()
    assert text.count('    duration: 150.0\n') == 1, name
    out = folder / name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text.replace('    duration: 150.0\n', f'    duration: {duration}\n'))
    return out


def executable(name: str) -> Path:
    """Return the installed executable ``name`` (what ``ros2 run rangeguide_ros name`` runs)."""
    return package_prefix() / 'lib' / 'rangeguide_ros' / name


def read_until(proc, stream, marker: str, seconds: float = 180.0) -> str:
    """
    Return what ``proc`` wrote on ``stream`` until ``marker``, its end or ``seconds``.

    Reads the pipe's file descriptor directly: a text stream's ``readline`` after
    ``select`` can pull the marker's line into Python's buffer, where ``select`` never
    sees it again (the wait then ran to its deadline) and ``communicate`` never reads
    it (the line was lost). Call ``communicate`` afterwards for the rest.
    """
    import select
    data, deadline = b'', time.monotonic() + seconds
    while marker.encode() not in data and time.monotonic() < deadline:
        if select.select([stream.fileno()], [], [], 0.5)[0]:
            chunk = os.read(stream.fileno(), 65536)
            if not chunk:
                break                            # the process closed the pipe: it ended
            data += chunk
        elif proc.poll() is not None:
            break
    return data.decode(errors='replace')


def node_env(domain: str) -> dict:
    """Return the environment for installed executables on DDS domain ``domain``."""
    site = next((package_prefix() / 'lib').glob('python3*/site-packages'))
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PYTHONPATH=f'{site}:{os.environ.get("PYTHONPATH", "")}', PYTHONUNBUFFERED='1')


GRAPH_OFFSET = 14     # the domain offset of in-process graphs (a module may set its own)


@pytest.fixture
def ros_graph(request):
    """
    Yield (make(cls, overrides), probe node, spin_until) on a private rclpy context.

    Its DDS domain is the test module's ``GRAPH_OFFSET`` (else conftest's), told to the
    context: ROS_DOMAIN_ID is whatever the worker's last test set, and a pursuer process
    a test before left on that domain (still shutting down) was "a second pursuer".
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    domain = isolate_dds(getattr(request.module, 'GRAPH_OFFSET', GRAPH_OFFSET))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(domain))
    executor = SingleThreadedExecutor(context=context)
    probe = rclpy.create_node('probe', context=context)
    executor.add_node(probe)
    made = []

    def make(cls, overrides=()):
        node = cls(context=context, parameter_overrides=list(overrides))
        executor.add_node(node)
        made.append(node)
        return node

    def spin_until(predicate, limit=300):
        for _ in range(limit):
            if predicate():
                return True
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    try:
        yield make, probe, spin_until
    finally:
        for node in made + [probe]:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


class DdsPeer:
    """
    The tests' side of a ROS graph: one node on its own rclpy context and DDS domain.

    ``node`` and ``executor`` (a SingleThreadedExecutor holding it); ``close()`` ends
    both. Every test that talks to node processes over DDS makes its node here.
    """

    def __init__(self, name: str, domain: str) -> None:
        """Start a context on DDS domain ``domain`` and a node ``name`` in it."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(domain))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        """Destroy the node and shut its context down (twice is harmless)."""
        import rclpy
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
            rclpy.try_shutdown(context=self.context)


class PursuerRig:
    """A ``pursuer`` process and a driver node in this one: range (and /clock) out, commands in."""

    def __init__(self, offset, args=(), range_qos=None, stamped=False):
        import subprocess
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Range
        deep = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
        self.domain = isolate_dds(offset)
        self.proc = subprocess.Popen(
            [str(executable('pursuer')), '--ros-args', '-p', 'range_timeout:=0.5', *args],
            env=node_env(self.domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        self.peer = DdsPeer('driver', self.domain)
        self.node, self.ex = self.peer.node, self.peer.executor
        self.cmds, self.states, self.diag = [], [], []
        if stamped:        # a TwistStamped pursuer (cmd_vel_stamped, robot.yaml)
            self.node.create_subscription(TwistStamped, 'cmd_vel', lambda m: self.cmds.append(
                (time.monotonic(), (m.twist.linear.x, m.twist.angular.z))), deep)
        else:
            self.node.create_subscription(Twist, 'cmd_vel', lambda m: self.cmds.append(
                (time.monotonic(), (m.linear.x, m.angular.z))), deep)
        self.node.create_subscription(Vector3Stamped, 'guidance/state', self.states.append, deep)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append, deep)
        self.range_pub = self.node.create_publisher(Range, 'range', range_qos or 10)
        self.clock_pub = self.node.create_publisher(Clock, '/clock', 10)
        deadline = time.monotonic() + 60
        while (self.node.count_subscribers('range') < 1
               or self.node.count_publishers('cmd_vel') < 1) and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.05)
        if self.node.count_subscribers('range') != 1:
            self.close()                   # no orphan process when the start fails
            raise AssertionError('the pursuer never subscribed')
        self.spin(0.5)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def send(self, stamp, value=5.0, pub=None, **fields):
        from rangeguide_ros.nodes.messages import seconds_to_stamp
        from sensor_msgs.msg import Range
        msg = Range(range=float(value), min_range=0.05, max_range=100.0, **fields)
        msg.header.stamp = seconds_to_stamp(stamp)
        (pub or self.range_pub).publish(msg)

    def clock(self, t):
        from rangeguide_ros.nodes.messages import seconds_to_stamp
        from rosgraph_msgs.msg import Clock
        self.clock_pub.publish(Clock(clock=seconds_to_stamp(t)))

    def stream(self, seconds, stamp_of, value_of=lambda k: 5.0 + 0.01 * math.sin(k / 5),
               rate=20.0, clock_of=None):
        """Publish ranges at ``rate`` for ``seconds``; return the send times."""
        sent = []
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < seconds:
            if clock_of is not None:
                self.clock(clock_of(k))
            self.send(stamp_of(k), value_of(k))
            sent.append(time.monotonic())
            k += 1
            self.spin(1.0 / rate)
        return sent

    def diag_values(self):
        for arr in reversed(self.diag):
            for status in arr.status:
                if status.name.endswith('guidance'):
                    return status, {kv.key: kv.value for kv in status.values}
        return None, {}

    def close(self, sig=None, keep=False):
        """
        Stop the process (SIGINT, or ``sig``); return its standard error.

        :param keep: keep the driver node (to read what came last); ``shutdown()`` ends it.
        """
        import subprocess
        self.proc.send_signal(signal.SIGINT if sig is None else sig)
        end = time.monotonic() + 10
        while self.proc.poll() is None and time.monotonic() < end:
            self.spin(0.05)              # take what it sends on its way out
        try:
            _, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        if not keep:
            self.shutdown()
        return err

    def shutdown(self):
        """End the driver node and its context (the process must be gone)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        self.peer.close()
        self.node = None


def _launch_path():
    """Return a PYTHONPATH that imports the real launch (native, or the shared snapshot)."""
    try:
        import launch_ros  # noqa: F401 - a native Jazzy install
        return ''
    except ImportError:
        pass
    vendor = Path(os.environ.get('RANGEGUIDE_LAUNCH_VENDOR',
                                 ROOT.parent / 'shared' / 'vendor' / 'ros2_launch'))
    if not (vendor / 'setup.sh').is_file():
        pytest.skip('the real ROS 2 launch is neither installed (native Jazzy) nor at '
                    f'{vendor} (set RANGEGUIDE_LAUNCH_VENDOR to the shared snapshot)')
    return vendor


@pytest.fixture(scope='session')
def launch_pythonpath(tmp_path_factory):
    """Return the PYTHONPATH entries that import the real launch (set up once)."""
    vendor = _launch_path()
    if vendor == '':
        return ''
    target = tmp_path_factory.mktemp('ros2_launch')
    out = subprocess.run(['bash', str(vendor / 'setup.sh'), str(target), sys.executable],
                         capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        pytest.skip(f'the shared launch snapshot did not set up: {out.stderr.strip()[-300:]}')
    return Path(out.stdout.strip().splitlines()[-1]).read_text().strip()


LAUNCH = """
import sys
from ros2launch.api import get_share_file_path_from_package, launch_a_launch_file
path = get_share_file_path_from_package(package_name='rangeguide_ros', file_name='sim.launch.py')
sys.exit(launch_a_launch_file(launch_file_path=path, launch_file_arguments=sys.argv[1:],
                              noninteractive=True))
"""
