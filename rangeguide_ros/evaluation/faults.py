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
The fault table: sensor and channel faults the closed loop must ride through, with bands.

Each row runs ``config/paper_maneuver.yaml`` with the fault (:func:`with_fault`)
and must hold the largest |d - d0| after :data:`SETTLED_AFTER` s within its band.
test_robustness asserts the rows; ``bench/seed_spread.py`` runs each over 30
sensor seeds, and the bands are that spread's mean + 4 sd where a row comes near
its band (docs/reliability.md gives the spreads).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, NamedTuple

from ..core.world.sensor import FaultConfig
from ..core.world.simulator import Scenario

__all__ = ['FAULT_ROWS', 'FaultRow', 'SETTLED_AFTER', 'with_fault']

SETTLED_AFTER = 90.0   # [s] the band holds from here on


class FaultRow(NamedTuple):
    """Sensor changes (:class:`RangeSensorConfig` fields), channel faults, the band [m]."""

    sensor: Mapping[str, Any]
    faults: FaultConfig
    band: float


FAULT_ROWS: dict[str, FaultRow] = {
    '30 % dropouts': FaultRow({'dropout_probability': 0.3}, FaultConfig(), 0.10),
    '5 % outliers of +-5 m': FaultRow({'outlier_probability': 0.05, 'outlier_size': 5.0},
                                      FaultConfig(), 0.10),
    '100 ms latency': FaultRow({}, FaultConfig(latency=0.1), 0.15),
    '10 % duplicated, 10 % reordered': FaultRow(
        {}, FaultConfig(duplicate_probability=0.1, reorder_probability=0.1), 0.10),
    # over 30 seeds mean 0.125 m, sd 0.036, worst 0.233: the band is mean + 4 sd (the old
    # 0.15 m, near seed 0's 0.118, failed 6 of the 30)
    '0.3 s silence bursts': FaultRow(
        {}, FaultConfig(burst_probability=0.005, burst_duration=0.3), 0.27),
    'dropouts, outliers, latency, 5 % duplicates and reorders': FaultRow(
        {'dropout_probability': 0.3, 'outlier_probability': 0.05, 'outlier_size': 5.0},
        FaultConfig(latency=0.1, duplicate_probability=0.05, reorder_probability=0.05), 0.15),
    # over 30 seeds mean 0.172 m, sd 0.071 m, worst 0.402 m: mean + 4 sd = 0.456 m
    'every fault at once': FaultRow(
        {'dropout_probability': 0.3, 'outlier_probability': 0.05, 'outlier_size': 5.0,
         'invalid_probability': 0.05},
        FaultConfig(latency=0.1, duplicate_probability=0.1, reorder_probability=0.1,
                    burst_probability=0.005, burst_duration=0.3), 0.46),
}


def with_fault(base: Scenario, row: FaultRow, seed: int | None = None) -> Scenario:
    """Return ``base`` with a row's sensor changes and channel faults (and a sensor seed)."""
    seeded = {} if seed is None else {'sensor_seed': seed}
    return dataclasses.replace(base, sensor=dataclasses.replace(base.sensor, **row.sensor),
                               faults=row.faults, **seeded)
