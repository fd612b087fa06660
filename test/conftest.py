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
