"""Shared fixtures: paths of the repository and its params files."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'


@pytest.fixture(scope='session')
def config_dir() -> Path:
    """Return the repository's config/ directory."""
    return CONFIG
