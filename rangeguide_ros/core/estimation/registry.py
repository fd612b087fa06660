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
The estimators by name, for parameter files: :data:`ESTIMATORS` and :func:`make_estimator`.

The pursuer's ``estimator`` parameter takes its choices from this registry, and
its parameters from what each estimator declares (``settings``, ``given``), so a
new estimator is registered here and nowhere else.
"""

from __future__ import annotations

from typing import Any

from .base import RangeRateEstimator
from .scalar import ConstantVelocityKalman, FiniteDifference, LevantDifferentiator
from .turning import TurnAwareKalman
from ..factory import build

__all__ = ['ESTIMATORS', 'make_estimator']

ESTIMATORS: dict[str, type[RangeRateEstimator]] = {
    cls.name: cls for cls in (TurnAwareKalman, FiniteDifference, ConstantVelocityKalman,
                              LevantDifferentiator)
}


def make_estimator(name: str, **settings: Any) -> RangeRateEstimator:
    """
    Build an estimator by name with keyword settings.

    :raises ConfigError: for an unknown name or a setting the estimator does not take.
    """
    return build(ESTIMATORS, 'estimator', name, **settings)
