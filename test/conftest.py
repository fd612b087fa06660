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


def isolate_dds(offset: int = 0) -> str:
    """Give this test process its own DDS domain on localhost; return the domain id."""
    domain = str(1 + (os.getpid() * 7 + offset) % 100)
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
