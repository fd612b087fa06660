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
A pytest helper for your own package: does a change alter what the pursuer commands.

Example (in your package's ``test/test_regression.py``)::

    from pathlib import Path

    from rangeguide_ros.testing import assert_bag_reproduces

    BAGS = Path(__file__).parent / 'bags'


    def test_new_gains_keep_the_recorded_commands():
        assert_bag_reproduces(BAGS / 'run_2026_12_01', BAGS.parent / 'config' / 'robot.yaml',
                              range_topic='/uwb/range', tolerance=1e-6)
"""

from __future__ import annotations

from pathlib import Path

from .bag.run import read_run
from .evaluation.regression import compare, Comparison, replay, Replayable
from .params.scenario import load_params_file

__all__ = ['assert_bag_reproduces']


def assert_bag_reproduces(bag: str | Path, params: str | Path, *,
                          range_topic: str | None = None, command_topic: str | None = None,
                          tolerance: float = 0.0, min_fraction: float = 1.0) -> Comparison:
    """
    Replay ``bag``'s ranges through the configuration of ``params``; assert the commands hold.

    :param min_fraction: share of the compared commands that must match (1: all).
    :return: the comparison, for further checks.
    :raises AssertionError: with the first divergence, if fewer commands match.
    """
    run = read_run(bag, range_topic=range_topic, command_topic=command_topic)
    config = Replayable.of_sections(load_params_file(params))
    result = compare(run, replay(run, config), tolerance=tolerance)
    if not (result.compared > 0 and result.matched >= min_fraction * result.compared):
        detail = result.first.describe() if result.first is not None else ''
        raise AssertionError(f'{bag}: {result.matched} of {result.compared} recorded commands '
                             f'reproduced within {tolerance:g} (replayed from '
                             f'{result.source}; paired {result.pairing}); {detail}')
    return result
