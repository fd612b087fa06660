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
