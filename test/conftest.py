"""Shared fixtures: paths of the repository and its params files."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'


@pytest.fixture(scope='session')
def config_dir() -> Path:
    """Return the repository's config/ directory."""
    return CONFIG


# Each test that talks DDS uses domain BASE + offset, offset in [0, DOMAIN_SPAN). Under
# pytest-xdist (make test runs 2 workers) worker N adds N * DOMAIN_SPAN. Two suites on one
# host stay apart when their bases are 2 * DOMAIN_SPAN apart: set RANGEGUIDE_TEST_DOMAIN
# (0-132; docs/testing.md). Unset, the base is drawn from the process id.
DOMAIN_SPAN = 50
WORKERS_MAX = 2           # the xdist workers the domain plan has room for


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


def install_space() -> Path:
    """Return the colcon install space that `make` built (or RANGEGUIDE_INSTALL)."""
    return Path(os.environ.get('RANGEGUIDE_INSTALL', ROOT / '.ws' / 'install'))


def executable(name: str) -> Path:
    """Return the installed executable ``name`` (what ``ros2 run rangeguide_ros name`` runs)."""
    return install_space() / 'rangeguide_ros' / 'lib' / 'rangeguide_ros' / name


def node_env(domain: str) -> dict:
    """Return the environment for installed executables on DDS domain ``domain``."""
    site = next((install_space() / 'rangeguide_ros' / 'lib').glob('python3*/site-packages'))
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PYTHONPATH=f'{site}:{os.environ.get("PYTHONPATH", "")}', PYTHONUNBUFFERED='1')


@pytest.fixture
def ros_graph():
    """Yield (make(cls, overrides), probe node, spin_until) on a private rclpy context."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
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
