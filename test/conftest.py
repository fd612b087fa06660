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


# Each test that talks DDS uses domain BASE + offset, offset in [0, DOMAIN_SPAN). Two suites
# on one host stay apart when their bases are DOMAIN_SPAN apart: set RANGEGUIDE_TEST_DOMAIN
# (0-182; README "Tests"). Unset, the base is drawn from the process id.
DOMAIN_SPAN = 50


def domain_base() -> int:
    """Return the first DDS domain of this test run (RANGEGUIDE_TEST_DOMAIN, or from the pid)."""
    text = os.environ.get('RANGEGUIDE_TEST_DOMAIN')
    if text is None:
        return (os.getpid() % 4) * DOMAIN_SPAN
    base = int(text)
    if not 0 <= base <= 232 - DOMAIN_SPAN:
        raise pytest.UsageError(f'RANGEGUIDE_TEST_DOMAIN must lie in 0-{232 - DOMAIN_SPAN}, '
                                f'got {text}')
    return base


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
