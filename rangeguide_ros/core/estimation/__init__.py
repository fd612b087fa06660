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
Range-rate estimation: the interface, scalar filters, the range-only EKF, the registry.

``base`` defines :class:`RangeRateEstimator`; ``scalar`` the filters on the range
alone; ``turning`` the default, a Kalman filter that also uses the pursuer's own
turning (``ego`` gives it the pursuer's motion, from commands or odometry);
``registry`` builds one by name.
"""

from .base import RangeEstimate, RangeRateEstimator
from .ego import EgoMotion, EgoPose
from .registry import ESTIMATORS, make_estimator
from .scalar import ConstantVelocityKalman, FiniteDifference, LevantDifferentiator
from .turning import TurnAwareKalman

__all__ = ['ESTIMATORS', 'ConstantVelocityKalman', 'EgoMotion', 'EgoPose', 'FiniteDifference',
           'LevantDifferentiator', 'RangeEstimate', 'RangeRateEstimator', 'TurnAwareKalman',
           'make_estimator']
